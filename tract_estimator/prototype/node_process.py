"""The real estimator node as a child process, for ``tract prototype --live``.

A minimal context manager: start ``python -m tract_estimator.ros.node`` with a parameter file,
sim time and a namespace, capture its output, and stop it with SIGINT (then SIGKILL) on exit.
The child inherits this process's environment, so ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE`` are whatever the caller set (the Makefile and the tests set
both); nothing here forces them.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from types import TracebackType
from typing import IO, Self

STOP_TIMEOUT_S = 5.0
"""How long the node gets to exit after SIGINT before it is killed [s]."""

_OUTPUT_TAIL_CHARS = 4000


class EstimatorNodeProcess:
    """``tract_estimator_node`` running in a child process while the block runs.

    Args:
        params_file: The ROS parameter file the node is given (``--params-file``).
        namespace: The node's namespace (``-r __ns:=...``), e.g. ``/tract_prototype``.
        use_sim_time: Whether the node follows ``/clock``.
    """

    def __init__(self, params_file: str | os.PathLike[str], *, namespace: str,
                 use_sim_time: bool = True) -> None:
        """Prepare the command; nothing starts before the block is entered."""
        self.command = [sys.executable, '-m', 'tract_estimator.ros.node', '--ros-args',
                        '--params-file', str(Path(params_file)), '-r', f'__ns:={namespace}',
                        '-p', f'use_sim_time:={"true" if use_sim_time else "false"}']
        self._output: IO[bytes] | None = None
        self._process: subprocess.Popen[bytes] | None = None

    def __enter__(self) -> Self:
        """Start the node; its standard output and error go to a temporary file."""
        self._output = tempfile.TemporaryFile()
        self._process = subprocess.Popen(self.command, stdout=self._output,
                                         stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Stop the node: SIGINT, then SIGKILL after :data:`STOP_TIMEOUT_S`."""
        self.stop()
        if self._output is not None:
            self._output.close()
            self._output = None

    @property
    def returncode(self) -> int | None:
        """The exit code once the node has exited, else None."""
        return None if self._process is None else self._process.poll()

    def running(self) -> bool:
        """Whether the node process is alive."""
        return self._process is not None and self._process.poll() is None

    def stop(self) -> int | None:
        """Ask the node to exit (SIGINT), kill it if it does not in time; its exit code."""
        process = self._process
        if process is None:
            return None
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        return process.returncode

    def output(self) -> str:
        """The last few thousand characters the node printed so far."""
        if self._output is None:
            return ''
        self._output.flush()
        self._output.seek(0)
        text = self._output.read().decode('utf-8', errors='replace')
        self._output.seek(0, os.SEEK_END)
        return text[-_OUTPUT_TAIL_CHARS:]
