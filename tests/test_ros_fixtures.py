"""The shared ROS test fixtures isolate each test (tests/conftest.py, tests/ros_fixtures.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from tests.ros_fixtures import RESERVED_DOMAIN_IDS, next_test_domain_id, spin_until


def test_session_talks_on_localhost_only() -> None:
    """Discovery stays on this machine during the whole test session."""
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_domain_ids_are_fresh_and_in_range() -> None:
    """Successive tests get different domains in 1..101, never 0, 57 or the session's own."""
    ids = [next_test_domain_id() for _ in range(50)]
    assert len(set(ids)) == len(ids)
    assert all(1 <= domain_id <= 101 for domain_id in ids)
    assert not RESERVED_DOMAIN_IDS & set(ids)
    assert {0, 57} <= RESERVED_DOMAIN_IDS
    session = os.environ.get('ROS_DOMAIN_ID', '')
    assert not session.isdigit() or int(session) in RESERVED_DOMAIN_IDS


def test_context_is_initialised_in_the_test_domain(
    ros_context: Context, ros_domain_id: int
) -> None:
    """``ros_context`` is a live context of its own, on the test's domain, not the global one."""
    import rclpy.utilities

    assert ros_context.ok()
    assert ros_context.get_domain_id() == ros_domain_id
    assert ros_context is not rclpy.utilities.get_default_context()


_CHILD = """
import os
import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

context = Context()
rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
print(context.get_domain_id(), os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'))
context.try_shutdown()
"""


def test_subprocess_environment_uses_the_test_domain(
    ros_env: dict[str, str], ros_domain_id: int
) -> None:
    """A subprocess given ``ros_env`` initialises rclpy in the test's domain, localhost only."""
    result = subprocess.run([sys.executable, '-c', _CHILD], env=ros_env, capture_output=True,
                            text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    domain, discovery = result.stdout.split()
    assert int(domain) == ros_domain_id
    assert discovery == 'LOCALHOST'
    # Not merely inherited: the session's own domain (the Makefile's 57, if set) is not used.
    assert os.environ.get('ROS_DOMAIN_ID') != domain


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
