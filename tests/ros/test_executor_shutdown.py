"""The node's executors: one whose construction a stop signal cuts short goes silently."""

from __future__ import annotations

import gc
import sys
from collections.abc import Callable
from typing import Any

import pytest
from rclpy import executors

from tract_estimator.ros.executors import make_executor


def _interrupted(self: Any, *args: object, **kwargs: object) -> None:
    raise KeyboardInterrupt('SIGTERM')


def _collect_half_built(make: Callable[[], object], monkeypatch: pytest.MonkeyPatch,
                        ) -> list[Any]:
    """What sys.unraisablehook saw collecting an executor interrupted in Executor.__init__."""
    unraisable: list[Any] = []
    with monkeypatch.context() as patch:
        patch.setattr(sys, 'unraisablehook', unraisable.append)
        patch.setattr(executors.Executor, '__init__', _interrupted)
        with pytest.raises(KeyboardInterrupt):
            make()
        gc.collect()
    return unraisable


@pytest.mark.parametrize(('kind', 'rclpy_class'), [
    ('single', executors.SingleThreadedExecutor),
    ('multi', executors.MultiThreadedExecutor),
])
def test_a_half_built_executor_is_collected_without_a_traceback(
        kind: str, rclpy_class: type[Any], monkeypatch: pytest.MonkeyPatch) -> None:
    """A KeyboardInterrupt inside the executor's constructor leaves nothing on stderr.

    A SIGTERM that arrived while the node's executor was being built (just after the start-up
    line) raised KeyboardInterrupt inside rclpy's ``Executor.__init__``; rclpy 7.1.6's executor,
    half built, then printed "Exception ignored in: Executor.__del__ ... no attribute
    '_sigint_gc'" when collected. rclpy's own class still does (the control), the node's not.
    """
    assert _collect_half_built(rclpy_class, monkeypatch), 'rclpy fixed: drop the workaround'
    assert _collect_half_built(lambda: make_executor(kind), monkeypatch) == []
