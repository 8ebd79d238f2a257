"""Fixtures shared by every test: a ROS environment that stays on this machine.

The one set of ROS fixtures of the suite, all on the one domain allocator
(:func:`tests.ros_fixtures.next_test_domain_id`): ``ros_domain_id`` (this test's domain),
``ros_env`` (a subprocess's environment), ``ros_context``, ``ros_executor`` and
``make_ros_node`` (rclpy in this test's own context), and ``ros`` (the node tests' harness,
:class:`tests.ros.harness.Ros`, with discovery OFF). rclpy is imported inside the fixtures
only, so tests that do not use them (the physics core's) never load it.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

import pytest
from hypothesis import settings

from tests.ros_fixtures import next_test_domain_id

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from tests.ros.harness import Ros

# CI machines are small and busy: no per-example deadline, and the same examples every run.
settings.register_profile('ci', deadline=None, derandomize=True, print_blob=True)
if os.environ.get('CI'):
    settings.load_profile('ci')


@pytest.fixture(autouse=True, scope='session')
def ros_environment() -> Iterator[None]:
    """Keep the ROS traffic of the test session on this machine.

    Sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and points ``AMENT_PREFIX_PATH`` at the
    running interpreter's prefix (the venv, where tract_estimator_msgs is installed), each only
    when the caller has not set it; both are restored after the session.
    """
    with pytest.MonkeyPatch.context() as patch:
        if not os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
            patch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        if not os.environ.get('AMENT_PREFIX_PATH'):
            patch.setenv('AMENT_PREFIX_PATH', sys.prefix)
        yield


@pytest.fixture
def ros_domain_id() -> int:
    """A ROS domain id of this test's own, in 1..101, never 57 nor the session's domain."""
    return next_test_domain_id()


@pytest.fixture
def ros(ros_domain_id: int, monkeypatch: pytest.MonkeyPatch) -> Iterator[Ros]:
    """The node tests' harness in this test's domain, discovery OFF (call ``init`` first).

    ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF`` are set for the test, so rclpy
    in this process talks to itself only; a test that starts another process sets LOCALHOST.
    """
    from tests.ros.harness import Ros

    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')
    harness = Ros(ros_domain_id)
    try:
        yield harness
    finally:
        harness.close()


@pytest.fixture
def ros_env(ros_domain_id: int) -> dict[str, str]:
    """Environment for a subprocess that talks ROS: this test's domain, localhost only."""
    return {
        **os.environ,
        'ROS_DOMAIN_ID': str(ros_domain_id),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
    }


@pytest.fixture
def ros_context(ros_domain_id: int) -> Iterator[Context]:
    """An initialised rclpy context of this test's own, shut down after the test.

    No signal handlers are installed, so Ctrl-C still reaches pytest.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(
        context=context,
        domain_id=ros_domain_id,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    try:
        yield context
    finally:
        context.try_shutdown()
        context.destroy()


@pytest.fixture
def ros_executor(ros_context: Context) -> Iterator[SingleThreadedExecutor]:
    """A single-threaded executor in ``ros_context``; add the test's nodes to it."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=ros_context)
    try:
        yield executor
    finally:
        executor.shutdown()


@pytest.fixture
def make_ros_node(
    ros_context: Context, ros_executor: SingleThreadedExecutor
) -> Iterator[Callable[[str], Node]]:
    """A factory of nodes in ``ros_context``, each added to ``ros_executor``.

    Call it with a node name; every node it made is destroyed after the test.
    """
    import rclpy

    nodes: list[Node] = []

    def make(name: str) -> Node:
        node = rclpy.create_node(name, context=ros_context)
        ros_executor.add_node(node)
        nodes.append(node)
        return node

    try:
        yield make
    finally:
        for node in reversed(nodes):
            ros_executor.remove_node(node)
            node.destroy_node()
