"""Fixtures of the node tests: a unique ROS domain with discovery OFF, and a Ros harness."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from .harness import Ros, unique_domain_id


@pytest.fixture
def domain_id(monkeypatch: pytest.MonkeyPatch) -> int:
    """A unique ROS_DOMAIN_ID, with discovery restricted to the process (OFF)."""
    domain = unique_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')
    return domain


@pytest.fixture
def ros(domain_id: int) -> Iterator[Ros]:
    """An isolated rclpy context for one test (call ``init`` first)."""
    harness = Ros(domain_id)
    try:
        yield harness
    finally:
        harness.close()
