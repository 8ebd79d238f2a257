"""Errors of a run through the live node process: one type, and the case that is bad input.

Every failure of ``tract replay --live`` and ``tract prototype --live`` is a
:class:`LiveRunError`: the node process could not be started, did not match the player's
topics in time, stopped answering, or exited. One subclass says that the fault is the input
rather than the run: :class:`NodeRefusedError`, the node exited at start-up because it refused
its parameter file or arguments (``tract`` exits 2 for it, 1 for any other
:class:`LiveRunError`; see :mod:`tract_estimator.cli.exit_codes`).
"""

from __future__ import annotations


class LiveRunError(RuntimeError):
    """A live run through the node process could not start or go on; the message says why."""


class NodeProcessError(LiveRunError):
    """The node process could not be started, exited early, or did not become ready."""


class NodeRefusedError(NodeProcessError, ValueError):
    """The node exited at start-up refusing its parameters or arguments (its words quoted).

    A ValueError too: the parameter file or the ``--ros-args`` are what is wrong.
    """
