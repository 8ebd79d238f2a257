"""The exit codes of every ``tract`` subcommand, and the one table of errors to codes.

A subcommand returns :class:`ExitCode` members for what it checks itself, and an error it
stops on gets the code :data:`EXIT_CODES` gives its class (the most derived class listed wins,
so a :class:`~tract_estimator.player.errors.NodeRefusedError` is bad input although every other
:class:`~tract_estimator.player.errors.LiveRunError` is a failed run). ``docs/interfaces.md``
shows the same table. A new subsystem adds its error types here, next to their kin.
"""

from __future__ import annotations

from tract_estimator.bag.errors import BagError
from tract_estimator.can.errors import CanInputError
from tract_estimator.cli.exit_status import ExitCode
from tract_estimator.core.errors import ParameterError
from tract_estimator.fleet.errors import FleetClusterError, FleetError
from tract_estimator.messages.errors import MessageDefinitionError
from tract_estimator.player.errors import LiveRunError, NodeRefusedError
from tract_estimator.prototype.errors import (
    ControllerLoadError,
    ControllerSettingsError,
    PrototypeError,
)

__all__ = ['EXIT_CODES', 'HANDLED_ERRORS', 'ExitCode', 'exit_code']


EXIT_CODES: dict[type[BaseException], ExitCode] = {
    # Bad input: the message names the argument, file, field or parameter.
    ParameterError: ExitCode.BAD_INPUT,  # also config's ParameterFileError
    BagError: ExitCode.BAD_INPUT,  # a bag that cannot be read, or written where asked
    CanInputError: ExitCode.BAD_INPUT,  # tract import-can: the log, the DBC or the map
    MessageDefinitionError: ExitCode.BAD_INPUT,
    ControllerLoadError: ExitCode.BAD_INPUT,
    ControllerSettingsError: ExitCode.BAD_INPUT,
    NodeRefusedError: ExitCode.BAD_INPUT,  # the node exited at start-up refusing its parameters
    FleetError: ExitCode.BAD_INPUT,  # tract fleet: the manifest, a URL, an option, --out
    # A run that could not finish.
    LiveRunError: ExitCode.FAILED,  # tract replay --live and tract prototype --live alike
    PrototypeError: ExitCode.FAILED,
    FleetClusterError: ExitCode.FAILED,  # tract fleet: the cluster does not start or answer
    # Interrupted.
    KeyboardInterrupt: ExitCode.INTERRUPTED,
}
"""The exit code of each error class a subcommand may stop on (subclasses included)."""

HANDLED_ERRORS: tuple[type[Exception], ...] = tuple(
    error for error in EXIT_CODES if issubclass(error, Exception))
"""The exception classes of :data:`EXIT_CODES`, for an ``except`` clause (KeyboardInterrupt,
a BaseException, is caught on its own)."""


def exit_code(error: BaseException) -> ExitCode:
    """The code :data:`EXIT_CODES` gives ``error``: that of its most derived class listed.

    Raises:
        TypeError: No class of ``error`` is listed (an error no subcommand should stop on:
            let it show its traceback).
    """
    for cls in type(error).__mro__:
        code = EXIT_CODES.get(cls)
        if code is not None:
            return code
    raise TypeError(f'no exit code for {type(error).__name__}')
