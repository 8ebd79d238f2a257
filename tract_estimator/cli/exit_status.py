"""What a ``tract`` subcommand returns to the shell, with no imports of its own.

The console scripts install their stop-signal handling before anything else is imported
(:mod:`tract_estimator.cli.entry_points`), so this enum lives apart from the table of errors to
codes (:mod:`tract_estimator.cli.exit_codes`, which re-exports it), whose imports reach every
subsystem.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ['ExitCode']


class ExitCode(IntEnum):
    """What a ``tract`` subcommand returns to the shell."""

    OK = 0
    FAILED = 1
    """A run that could not finish: the live node stopped answering or exited, a controller
    returned a non-finite command, the node exited non-zero when stopped."""
    BAD_INPUT = 2
    """Bad arguments, parameter file or bag (also one the node itself refuses at start-up);
    the message names the problem."""
    INTERRUPTED = 130
    """Stopped by SIGINT or SIGTERM; the output bag holds what was done so far."""
