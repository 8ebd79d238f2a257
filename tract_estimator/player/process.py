"""The estimator node as a separate process, started and stopped by a context manager.

:class:`NodeProcess` runs ``python -m tract_estimator.ros.node`` with a parameter file, extra
``--ros-args`` and the caller's environment (nothing ROS-specific is forced: the caller chooses
``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE``). The node's standard output and error
go to a temporary file, so that a node which exits early is reported with its own messages.
The process stays in the caller's process group, so a Ctrl-C at the terminal (or a signal to the
group) reaches the node too; the caller stops it with SIGINT when done, and kills it if it does
not exit in time. On Linux the node is started through
:mod:`tract_estimator.player.die_with_parent`, so the kernel kills it (SIGKILL) when the caller
dies in any way, SIGKILL included: no node is left behind. Elsewhere a caller killed outright
leaves its node running.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Self

from tract_estimator.player.errors import NodeProcessError, NodeRefusedError

NODE_MODULE = 'tract_estimator.ros.node'
LAUNCHER_MODULE = 'tract_estimator.player.die_with_parent'

STARTUP_TIMEOUT_S = 30.0
"""Default longest wait for the node's topics to appear [s] (start-up takes ~1 s here)."""

STOP_TIMEOUT_S = 10.0
"""Default longest wait for the node to exit after SIGINT before it is killed [s]."""

OUTPUT_TAIL_CHARS = 4000
"""How much of the end of the node's output an error message quotes [characters]."""


_REFUSALS = {1: 'its parameters are invalid',
             2: 'its arguments or parameter file were refused'}
"""What the node's exit codes at start-up mean (``docs/node.md``)."""


class NodeProcess:
    """The ``tract_estimator`` node in a subprocess; use it as a context manager.

    Args:
        params_file: ROS parameter file given with ``--params-file``.
        ros_args: More arguments after ``--ros-args`` (``-p use_sim_time:=true``,
            ``-r __ns:=/car1``, ...).
        env: Environment of the process; the caller's (``os.environ``) when None.
        executor: The node's ``--executor`` (``single`` or ``multi``).
        stop_timeout_s: Longest wait for the node to exit after SIGINT before killing it [s].
    """

    def __init__(self, params_file: str | os.PathLike[str], *, ros_args: Sequence[str] = (),
                 env: Mapping[str, str] | None = None, executor: str = 'single',
                 stop_timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Prepare the command line; nothing starts before ``start`` or ``with``."""
        self.params_file = Path(params_file)
        self.command = [sys.executable, '-m', NODE_MODULE, '--executor', executor,
                        '--ros-args', '--params-file', str(self.params_file), *ros_args]
        self.env = dict(os.environ if env is None else env)
        # Unbuffered, so that the log file holds everything up to the moment the node exits.
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.stop_timeout_s = stop_timeout_s
        self.returncode: int | None = None
        self._process: subprocess.Popen[bytes] | None = None
        self._log: IO[bytes] | None = None

    def __enter__(self) -> Self:
        """Start the node."""
        self.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Stop the node, also when leaving on an exception."""
        self.stop()

    @property
    def pid(self) -> int | None:
        """The process id while the node runs (None before start)."""
        return self._process.pid if self._process is not None else None

    def start(self) -> None:
        """Start the node process; NodeProcessError if it cannot be started.

        Call it from a thread that outlives the node (see
        :mod:`~tract_estimator.player.die_with_parent`).
        """
        if self._process is not None:
            raise NodeProcessError('the node process was started already')
        # Closed by close(): the output outlives the process, for error messages.
        self._log = tempfile.TemporaryFile(prefix='tract_node_')  # noqa: SIM115
        command = self.command
        if sys.platform.startswith('linux'):
            command = [sys.executable, '-m', LAUNCHER_MODULE, str(os.getpid()), *command]
        try:
            self._process = subprocess.Popen(
                command, env=self.env, stdin=subprocess.DEVNULL, stdout=self._log,
                stderr=subprocess.STDOUT)
        except OSError as err:
            self._log.close()
            self._log = None
            raise NodeProcessError(f'cannot start the node ({self.command[0]}): '
                                   f'{err.strerror}') from err

    def poll(self) -> int | None:
        """The exit code once the node has exited, else None."""
        if self._process is None:
            return self.returncode
        code = self._process.poll()
        if code is not None:
            self.returncode = code
        return code

    def output(self) -> str:
        """What the node has written to standard output and error so far."""
        if self._log is None:
            return ''
        self._log.flush()
        position = self._log.tell()
        try:
            self._log.seek(0)
            return self._log.read().decode('utf-8', errors='replace')
        finally:
            self._log.seek(position)

    def output_tail(self, chars: int = OUTPUT_TAIL_CHARS) -> str:
        """The last ``chars`` characters of :meth:`output`, stripped; ``...`` marks a cut."""
        text = self.output().strip()
        return '...' + text[-chars:] if len(text) > chars else text

    def exit_error(self, when: str, *, starting: bool = False) -> NodeProcessError:
        """The error for a node that exited (code known) ``when`` (``'at start-up'`` ...).

        At start-up (``starting``) the node's own exit codes mean it refused its input: 1 its
        parameters, 2 its arguments or parameter file; that is a :class:`NodeRefusedError`.
        """
        code = self.returncode
        text = self.output_tail()
        reason = _REFUSALS.get(code or 0) if starting else None
        message = (f'the tract_estimator node exited with code {code} {when}: '
                   f'{reason or "it failed"} (parameter file {self.params_file})')
        if text:
            message = f'{message}; it said:\n{text}'
        return NodeRefusedError(message) if reason else NodeProcessError(message)

    def wait_until(self, ready: Callable[[], bool], *, spin: Callable[[float], None],
                   timeout_s: float = STARTUP_TIMEOUT_S, what: str = 'ready') -> None:
        """Call ``spin(step_s)`` until ``ready()`` holds, watching the process meanwhile.

        Args:
            ready: The condition, e.g. "the player has discovered the node's publishers".
            spin: Does the caller's ROS work for at most the given time [s].
            timeout_s: Longest wait [s].
            what: What is awaited, for the error message.

        Raises:
            NodeRefusedError: The node exited first refusing its parameters or arguments (with
                its output).
            NodeProcessError: The node exited first otherwise, or the time ran out.
        """
        deadline = time.monotonic() + timeout_s
        while not ready():
            if self.poll() is not None:
                raise self.exit_error('at start-up', starting=True)
            if time.monotonic() > deadline:
                raise NodeProcessError(f'the tract_estimator node was not {what} within '
                                       f'{timeout_s:g} s (parameter file {self.params_file})')
            spin(0.02)

    def stop(self) -> int | None:
        """Stop the node: SIGINT, wait, SIGKILL on timeout; return the exit code.

        Later calls return the same code. A node killed after the timeout reports its
        negative signal number, as ``subprocess`` does.
        """
        process = self._process
        if process is None:
            return self.returncode
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=self.stop_timeout_s)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.returncode = process.returncode
        self._process = None
        return self.returncode

    def close(self) -> None:
        """Stop the node and discard its output."""
        self.stop()
        if self._log is not None:
            self._log.close()
            self._log = None
