"""Exit codes shared by every ``tract`` subcommand."""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """What a ``tract`` subcommand returns to the shell."""

    OK = 0
    FAILED = 1
    """A run that could not finish, e.g. the node process stopped during ``tract prototype``."""
    BAD_INPUT = 2
    """Bad arguments, parameter file or bag; the message names the problem."""
    INTERRUPTED = 130
    """Stopped by SIGINT or SIGTERM; the output bag holds what was done so far."""
