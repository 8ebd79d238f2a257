"""The executors the package's nodes spin in, and their context's shutdown, safe to interrupt.

rclpy 7.1.6's ``Executor.__del__`` reads ``self._sigint_gc``, which ``__init__`` sets last: an
executor whose construction a stop signal interrupts (KeyboardInterrupt) or a context shut down
under it (RCLError) prints "Exception ignored in: Executor.__del__" with a traceback when it is
collected. The class default here lets such a half-built executor go silently.

rclpy's own signal handler shuts the default context down from its signal thread while the main
thread handles the same signal: :func:`shutdown_context` is ``try_shutdown`` that accepts losing
that race ("rcl_shutdown already called") instead of ending the process with a traceback, and
:func:`spin_until_stopped` accepts the same for an executor caught between two waits. Both
catch ``Exception`` and re-raise it while the context still runs, rather than import rclpy's
``RCLError`` from its private ``_rclpy_pybind11`` module.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

import rclpy.logging
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.utilities import ok, try_shutdown

from tract_estimator.ros import stop_signals
from tract_estimator.ros.node_base import TypedNode
from tract_estimator.ros.parameters import RclpyChangedError

__all__ = ['EXECUTOR_KINDS', 'make_executor', 'run_node', 'run_until_stopped',
           'shutdown_context', 'spin_until_stopped']

EXECUTOR_KINDS = ('single', 'multi')
"""The node's ``--executor`` choices: SingleThreadedExecutor (the default) or Multi."""


class _SingleThreadedExecutor(SingleThreadedExecutor):
    _sigint_gc = None  # type: ignore[assignment]  # rclpy's shutdown() sets None too


class _MultiThreadedExecutor(MultiThreadedExecutor):
    _sigint_gc = None  # type: ignore[assignment]  # as for _SingleThreadedExecutor


def make_executor(kind: str = 'single') -> Executor:
    """A new executor of ``kind`` (:data:`EXECUTOR_KINDS`) on the default context."""
    if kind == 'multi':
        return _MultiThreadedExecutor()
    return _SingleThreadedExecutor()


@contextmanager
def _stop_signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM held pending in this thread meanwhile (delivered on exit)."""
    if not hasattr(signal, 'pthread_sigmask'):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    before = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


def shutdown_context() -> None:
    """Shut the default context down unless it already is, whoever does it first.

    Between ``try_shutdown``'s check and its ``rcl_shutdown``, rclpy's signal thread may shut
    the context down itself; the RCLError that follows is re-raised only if the context is
    still running afterwards (a real failure).
    """
    try:
        try_shutdown()
    except Exception:  # rclpy raises its RCLError, a private type, here
        if ok():
            raise


def spin_until_stopped(executor: Executor) -> None:
    """Spin ``executor`` until a stop signal, an external shutdown or the context's shutdown.

    rclpy's SIGINT handler shuts the context down from its own thread; an executor caught
    between two waits then fails to build its wait set (RCLError). That is the shutdown asked
    for: only an error raised while the context still runs is re-raised.
    """
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if ok():
            raise


def run_until_stopped(prog: str, run: Callable[[], int]) -> int:
    """A node process's main: ``run()``'s exit code, or 0 for a stop signal while starting.

    Marks the program running for :mod:`tract_estimator.ros.stop_signals` (a stop signal now
    raises KeyboardInterrupt); one that arrives before ``run`` is spinning (which catches its
    own) ends it with one line on standard error, ``PROG: stopped by SIGTERM while starting``.
    """
    stop_signals.running()
    try:
        return run()
    except KeyboardInterrupt:
        received = stop_signals.received()
        print(f'{prog}: stopped by {received.name if received else "SIGINT"} while starting',
              file=sys.stderr)
        shutdown_context()
        return 0


NodeT = TypeVar('NodeT', bound=TypedNode)


def run_node(build: Callable[[], NodeT], *, logger_name: str,
             refusals: tuple[type[Exception], ...], describe: Callable[[Exception], str] = str,
             executor_kind: str = 'single',
             before_destroy: Callable[[NodeT], None] | None = None) -> int:
    """Build a node on the initialised default context, spin it until stopped; the exit code.

    1 when ``build`` raises one of ``refusals`` (logged as ``describe`` gives it) or
    RclpyChangedError; 0 after an external shutdown or a stop signal, also one that shuts the
    context down under the constructor. A KeyboardInterrupt while building is left to
    :func:`run_until_stopped`. ``before_destroy`` runs before the executor and the node are
    shut down (a reader thread to stop, say).
    """
    refused: tuple[type[Exception], ...] = (*refusals, RclpyChangedError)
    try:
        node = build()
    except refused as err:
        rclpy.logging.get_logger(logger_name).error(describe(err))
        shutdown_context()
        return 1
    except ExternalShutdownException:  # stopped while starting up
        shutdown_context()
        return 0
    except Exception:
        if ok():
            raise
        shutdown_context()  # a stop signal shut the context down under the constructor
        return 0
    # A stop signal raised (KeyboardInterrupt) inside rclpy's constructors leaves a half-built
    # guard condition whose __del__ prints a traceback: held back until the executor is whole,
    # then it ends the start-up as any other (run_until_stopped).
    with _stop_signals_held():
        executor = make_executor(executor_kind)
        executor.add_node(node)
    try:
        spin_until_stopped(executor)
    finally:
        if before_destroy is not None:
            before_destroy(node)
        executor.shutdown()
        node.destroy_node()
        shutdown_context()
    return 0
