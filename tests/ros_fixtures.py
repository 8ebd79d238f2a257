"""Helpers for tests that talk over real rclpy publishers and subscriptions.

:func:`next_test_domain_id` is the test suite's one allocator of ROS domains. The pytest
fixtures built on it live in ``tests/conftest.py``: ``ros_domain_id``, ``ros_env`` (for
subprocesses), ``ros_context``, ``ros_executor``, ``make_ros_node`` and ``ros`` (the node
tests' threaded harness, ``tests/ros/harness.py``). Each test gets its own
``rclpy.context.Context`` in its own ROS domain, so tests neither share rclpy state nor hear
each other, nor any other ROS program on the machine.

Example::

    from tests.ros_fixtures import spin_until

    def test_echo(make_ros_node, ros_executor):
        node = make_ros_node('echo')
        ...
        assert spin_until(ros_executor, lambda: len(received) == 1)
"""

from __future__ import annotations

import itertools
import os
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable

    from rclpy.executors import Executor

# The ROS domain that the Makefile gives interactive use (`make demo`, 57) and the one the test
# session was started in (`make test ROS_DOMAIN_ID=12`); tests stay off both, and off 0, the
# default domain of every other ROS program. Up to 101 the DDS ports of all participants stay
# below the Linux ephemeral port range.
_SESSION_DOMAIN = os.environ.get('ROS_DOMAIN_ID', '').strip()
RESERVED_DOMAIN_IDS = frozenset({0, 57, *([int(_SESSION_DOMAIN)] if _SESSION_DOMAIN.isdigit()
                                          else [])})
TEST_DOMAIN_IDS = tuple(d for d in range(102) if d not in RESERVED_DOMAIN_IDS)

_domain_counter = itertools.count()


def next_test_domain_id() -> int:
    """Return a ROS domain id for the next test of this process.

    Successive calls walk through ``TEST_DOMAIN_IDS`` from an offset given by the process id,
    so that the tests of one process never share a domain (until 100 tests have run) and two
    test processes started side by side (two worktrees, two pytest-xdist workers) most likely
    start far apart.

    Returns:
        A domain id in 1..101 that is not 57 nor the session's ``ROS_DOMAIN_ID``.
    """
    index = (os.getpid() + next(_domain_counter)) % len(TEST_DOMAIN_IDS)
    return TEST_DOMAIN_IDS[index]


def spin_until(
    executor: Executor,
    predicate: Callable[[], bool],
    *,
    timeout_sec: float = 10.0,
    step_sec: float = 0.01,
) -> bool:
    """Spin an executor until a condition holds or the time runs out.

    Args:
        executor: The executor whose nodes' callbacks should run.
        predicate: Checked before every spin; spinning stops as soon as it returns True.
        timeout_sec: Longest time to spin [s].
        step_sec: Longest wait for work in one ``spin_once`` [s].

    Returns:
        The last value of ``predicate()``: False means the time ran out.
    """
    deadline = time.monotonic() + timeout_sec
    while not predicate():
        remaining_sec = deadline - time.monotonic()
        if remaining_sec <= 0.0:
            return predicate()
        executor.spin_once(timeout_sec=min(step_sec, remaining_sec))
    return True
