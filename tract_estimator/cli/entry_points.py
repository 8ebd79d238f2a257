"""The console scripts (``tract``, ``tract_estimator_node``, ``tract_can_bridge``): signals first.

Each installs the stop-signal handling (:mod:`tract_estimator.ros.stop_signals`) before importing
the program, whose imports (rclpy, the messages, numpy) take most of a second: a SIGINT or
SIGTERM meanwhile ends the process with one line, never a traceback or a death by signal.
"""

from __future__ import annotations

from tract_estimator.cli.exit_status import ExitCode
from tract_estimator.ros import stop_signals


def tract() -> int:
    """Run the ``tract`` command with the process arguments; return its exit code."""
    stop_signals.install('tract', ExitCode.INTERRUPTED)
    from tract_estimator.cli.main import main

    return main()


def tract_estimator_node() -> int:
    """Run the estimator node with the process arguments; return its exit code."""
    stop_signals.install('tract_estimator_node', 0)
    from tract_estimator.ros.node import main

    return main()


def tract_can_bridge() -> int:
    """Run the CAN bridge node with the process arguments; return its exit code."""
    stop_signals.install('tract_can_bridge', 0)
    from tract_estimator.ros.can_bridge import main

    return main()
