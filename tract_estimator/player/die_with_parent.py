"""``python -m tract_estimator.player.die_with_parent PID COMMAND...``: COMMAND dies with PID.

:class:`~tract_estimator.player.process.NodeProcess` starts the node through this launcher. On
Linux it asks the kernel (``prctl(PR_SET_PDEATHSIG, SIGKILL)``, see prctl(2)) to kill it the
moment its parent dies, however the parent dies (SIGKILL included, which runs no clean-up
code), and then replaces itself with COMMAND (``execv``: same process id; the setting survives
the exec). If the parent is no longer PID when the setting is made, it already died: the
launcher exits 1 without running COMMAND. Elsewhere (no ``prctl``) COMMAND is run as it is.

A launcher process rather than ``subprocess.Popen(preexec_fn=...)``: the caller runs rclpy
and Fast DDS threads, and Python code between fork and exec is not safe in a threaded process.

The kernel sends the signal when the *thread* that started the child ends, so the caller
starts the node from a thread that outlives it (the main thread, in every caller here).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections.abc import Sequence

PR_SET_PDEATHSIG = 1
"""prctl(2) option: the signal the calling process gets when its parent dies."""


def set_parent_death_signal(signum: int) -> bool:
    """Have the kernel send ``signum`` to this process when its parent dies.

    Returns:
        True if set (Linux); False where the kernel has no such setting.

    Raises:
        OSError: prctl refused the setting.
    """
    if not sys.platform.startswith('linux'):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signum, 0, 0, 0) != 0:
        number = ctypes.get_errno()
        raise OSError(number, f'prctl(PR_SET_PDEATHSIG): {os.strerror(number)}')
    return True


def main(argv: Sequence[str]) -> int:
    """Set the parent-death signal, check the parent is still ``argv[0]``, exec the rest."""
    if len(argv) < 2 or not argv[0].isdigit():
        print('usage: python -m tract_estimator.player.die_with_parent PID COMMAND...',
              file=sys.stderr)
        return 2
    parent, command = int(argv[0]), list(argv[1:])
    if set_parent_death_signal(signal.SIGKILL) and os.getppid() != parent:
        return 1
    os.execv(command[0], command)
    return 1  # not reached: execv replaces the process or raises


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
