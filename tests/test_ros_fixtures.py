"""The shared ROS test fixtures isolate each test (tests/conftest.py, tests/ros_fixtures.py)."""

from __future__ import annotations

import os
import time

from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from tests.ros_fixtures import RESERVED_DOMAIN_IDS, next_test_domain_id, spin_until


def test_session_talks_on_localhost_only() -> None:
    """Discovery stays on this machine during the whole test session."""
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_domain_ids_are_fresh_and_in_range() -> None:
    """Successive tests get different domains in 1..101, never the interactive 57 nor 0."""
    ids = [next_test_domain_id() for _ in range(50)]
    assert len(set(ids)) == len(ids)
    assert all(1 <= domain_id <= 101 for domain_id in ids)
    assert not RESERVED_DOMAIN_IDS & set(ids)


def test_context_is_initialised_in_the_test_domain(
    ros_context: Context, ros_domain_id: int
) -> None:
    """``ros_context`` is a live context of its own, on the test's domain, not the global one."""
    import rclpy.utilities

    assert ros_context.ok()
    assert ros_context.get_domain_id() == ros_domain_id
    assert ros_context is not rclpy.utilities.get_default_context()


def test_subprocess_environment_uses_the_test_domain(
    ros_env: dict[str, str], ros_domain_id: int
) -> None:
    """``ros_env`` hands a subprocess the test's domain and localhost-only discovery."""
    assert ros_env['ROS_DOMAIN_ID'] == str(ros_domain_id)
    assert ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_spin_until_stops_as_soon_as_the_predicate_holds(
    ros_executor: SingleThreadedExecutor,
) -> None:
    """A predicate that already holds returns True without spinning."""
    assert spin_until(ros_executor, lambda: True, timeout_sec=0.0)


def test_spin_until_gives_up_after_the_timeout(ros_executor: SingleThreadedExecutor) -> None:
    """A predicate that never holds returns False after about ``timeout_sec``."""
    start = time.monotonic()
    assert not spin_until(ros_executor, lambda: False, timeout_sec=0.2)
    assert 0.2 <= time.monotonic() - start < 2.0
