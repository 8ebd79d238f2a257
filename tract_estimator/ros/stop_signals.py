"""SIGINT and SIGTERM stop the ``tract`` command and the node cleanly, from their first moment.

The process entry points (:mod:`tract_estimator.cli.entry_points` for the console scripts, and
the ``python -m`` mains of ``tract_estimator.ros.node`` and ``tract_estimator.cli.main``) call
:func:`install` as their very first statement, before the imports that take most of a second
(rclpy, the message packages, numpy). It lives in ``ros`` because the node needs it and the CLI
sits above; it imports nothing but the standard library, and nothing of ROS.

Until the program says it is running (:func:`running`) a stop signal ends the process at once
with one line on standard error and the program's exit code: there is nothing to clean up while
modules are still loading, and a KeyboardInterrupt raised inside an import would print a
traceback. Once running, the first SIGINT or SIGTERM raises KeyboardInterrupt in the main
thread, the same for both, which the program catches to shut down in order; further signals
during that shutdown are ignored.

rclpy installs its own handler on ``rclpy.init`` and calls the one it found, this one, after
shutting its contexts down; so nothing here may call :func:`signal.signal` after ``rclpy.init``
(that would replace rclpy's handler), which is why the phases are a state, not reinstalls.
"""

from __future__ import annotations

import os
import signal
import sys
from types import FrameType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _StopHandler:
    """The one handler of both signals; see the module docstring for its phases."""

    def __init__(self, prog: str, exit_code: int) -> None:
        self.prog = prog
        self.exit_code = exit_code
        self.running = False
        self.received: signal.Signals | None = None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum)
        if not self.running:
            os.write(sys.stderr.fileno(),
                     f'{self.prog}: stopped by {name.name} while starting\n'.encode())
            os._exit(self.exit_code)
        if self.received is not None:
            return  # already stopping: a second Ctrl-C must not break the shutdown
        self.received = name
        raise KeyboardInterrupt(name.name)


_handler: _StopHandler | None = None


def install(prog: str, exit_code: int) -> None:
    """Make SIGINT and SIGTERM end the process with one line and ``exit_code``, from now on.

    Called by the process entry points only (:mod:`tract_estimator.cli.entry_points` and the
    ``python -m`` mains), never on import, so that a test process keeps its own handlers. A
    later call acts as :func:`rename`.
    """
    global _handler  # one handler per process, as there is one disposition per signal
    if _handler is not None:
        rename(prog, exit_code)
        return
    _handler = _StopHandler(prog, exit_code)
    for signum in STOP_SIGNALS:
        signal.signal(signum, _handler)


def rename(prog: str, exit_code: int) -> None:
    """Change the program name and exit code, if installed and not running yet."""
    if _handler is not None and not _handler.running:
        _handler.prog, _handler.exit_code = prog, exit_code


def running() -> None:
    """The program is past its imports: a stop signal now raises KeyboardInterrupt, once."""
    if _handler is not None:
        _handler.running = True


def received() -> signal.Signals | None:
    """The stop signal received since :func:`running`, None if there was none."""
    return _handler.received if _handler is not None else None


def prog() -> str:
    """The program name given to :func:`install` ('' before it)."""
    return _handler.prog if _handler is not None else ''
