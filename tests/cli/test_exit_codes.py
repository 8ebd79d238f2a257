"""One exit-code table for every ``tract`` subcommand, the live players' errors included."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from tract_estimator.bag.errors import BagError
from tract_estimator.cli import limits
from tract_estimator.cli.exit_codes import EXIT_CODES, HANDLED_ERRORS, ExitCode, exit_code
from tract_estimator.cli.main import main
from tract_estimator.config.errors import ParameterFileError
from tract_estimator.core.errors import ParameterError
from tract_estimator.messages.errors import MessageDefinitionError
from tract_estimator.player.errors import LiveRunError, NodeProcessError, NodeRefusedError
from tract_estimator.prototype.errors import (
    ControllerLoadError,
    ControllerSettingsError,
    LiveLoopError,
    PrototypeError,
)


@pytest.mark.parametrize(('error', 'code'), [
    (ParameterError(['vehicle.mass_kg = -1.0: must be > 0']), ExitCode.BAD_INPUT),
    (ParameterFileError(['cannot read the file']), ExitCode.BAD_INPUT),
    (BagError('bag.mcap: not an MCAP file'), ExitCode.BAD_INPUT),
    (MessageDefinitionError('no such type'), ExitCode.BAD_INPUT),
    (ControllerLoadError("cannot import 'x'"), ExitCode.BAD_INPUT),
    (ControllerSettingsError(['controller.kp_nm = -1.0: must be >= 0']), ExitCode.BAD_INPUT),
    (NodeRefusedError('the node exited with code 1 at start-up'), ExitCode.BAD_INPUT),
    (NodeProcessError('the node did not match within 30 s'), ExitCode.FAILED),
    (LiveRunError('the node did not answer'), ExitCode.FAILED),
    (PrototypeError('controller returned nan'), ExitCode.FAILED),
    (KeyboardInterrupt(), ExitCode.INTERRUPTED),
])
def test_each_error_has_the_code_of_its_most_derived_class(error: BaseException,
                                                           code: ExitCode) -> None:
    """Bad input 2, a run that could not finish 1, interrupted 130; subclasses decide first."""
    assert exit_code(error) is code


def test_both_live_players_fail_with_one_error_type() -> None:
    """Both live players raise the same class; it is a failed run, exit 1."""
    from tract_estimator.replay.live import LiveReplayError

    assert LiveReplayError is LiveRunError
    assert LiveLoopError is LiveRunError
    assert exit_code(LiveReplayError('gone')) == exit_code(LiveLoopError('gone')) == 1


def test_an_error_no_subcommand_expects_has_no_code() -> None:
    """A bug is not mapped to a code: exit_code refuses it, so its traceback shows."""
    with pytest.raises(TypeError, match='no exit code for ZeroDivisionError'):
        exit_code(ZeroDivisionError())
    assert ZeroDivisionError not in HANDLED_ERRORS
    assert set(HANDLED_ERRORS) == set(EXIT_CODES) - {KeyboardInterrupt}


@pytest.mark.parametrize(('error', 'code'), [
    (LiveRunError('the node did not answer'), 1),
    (NodeRefusedError('the node refused its parameters'), 2),
    (KeyboardInterrupt(), 130),
])
def test_an_error_a_subcommand_lets_through_exits_with_the_tables_code(
        error: BaseException, code: int, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """The entry point prints one line naming the subcommand and returns the table's code."""
    def fail(arguments: argparse.Namespace) -> int:
        raise error

    monkeypatch.setattr(limits, 'run', fail)
    assert main(['limits', '--params', 'any.yaml']) == code
    err = capsys.readouterr().err
    assert err.startswith('tract limits: ') and err.count('\n') == 1
    assert 'Traceback' not in err


def test_the_console_scripts_install_stop_signals_before_importing_the_subsystems() -> None:
    """Importing the entry points loads only the exit-status enum and the stop-signal module.

    Anything more would widen the window in which a SIGINT or SIGTERM at start-up ends the
    process with a traceback; the error table (which reaches every subsystem, the CAN and bag
    libraries included) is imported only with the program.
    """
    probe = (
        'import sys\n'
        'import tract_estimator.cli.entry_points\n'
        "print(' '.join(sorted(m for m in sys.modules if m.startswith('tract_estimator'))))\n"
        "print(' '.join(m for m in ('rclpy', 'numpy', 'mcap', 'cantools', 'can', 'yaml')\n"
        '               if m in sys.modules))\n')
    done = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                          check=True, timeout=60)
    ours, libraries = [*done.stdout.splitlines(), '', ''][:2]
    assert set(ours.split()) == {
        'tract_estimator', 'tract_estimator.compiled', 'tract_estimator.cli',
        'tract_estimator.cli.entry_points',
        'tract_estimator.cli.exit_status', 'tract_estimator.ros',
        'tract_estimator.ros.stop_signals'}
    assert libraries == ''


def test_the_node_does_not_import_the_analysts_libraries() -> None:
    """The node's import closure holds none of the replay, fleet or CAN libraries."""
    probe = (
        'import sys\n'
        'import tract_estimator.ros.node\n'
        "print(' '.join(m for m in ('mcap', 'mcap_ros2', 'rosbags', 'cantools', 'can',\n"
        "                          'pyarrow', 'dask', 'distributed', 'matplotlib')\n"
        '               if m in sys.modules))\n')
    done = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                          check=True, timeout=60)
    assert done.stdout.strip() == ''


def test_exit_codes_re_exports_the_exit_status_enum() -> None:
    """``tract_estimator.cli.exit_codes.ExitCode`` (the documented name) is the same enum."""
    from tract_estimator.cli import exit_status

    assert ExitCode is exit_status.ExitCode
