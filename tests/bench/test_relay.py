"""The benchmark's relay publishes what the node publishes per input, in bytes, header copied."""

from __future__ import annotations

import pytest

from bench.relay import _tails
from tests.ros.harness import RWD_CONFIG, Ros
from tract_estimator.core.friction import FrictionSource
from tract_estimator.messages.cdr import encode_wheel_quad
from tract_estimator.messages.outputs import OUTPUTS, OutputEncoder
from tract_estimator.runtime import OutputRecord, Status

_RECORD = OutputRecord(
    stamp_ns=1_700_000_000_123_456_789, status=Status.OK, wheel_loads_n=(4000.0,) * 4,
    drive_force_n=1.0, traction_limit_n=2.0, margin=0.5, speed_mps=3.0, accel_mps2=0.1,
    friction_coefficient=0.8, slip_ratio=(0.01,) * 4, torque_cap_nm=200.0, cap_active=False,
    engine_torque_nm=120.0, gear=2, friction_std=0.1, friction_lower_bound=0.2,
    friction_utilization=0.3, friction_source=FrictionSource(0))


@pytest.mark.parametrize('frame_id', ['', 'a', 'abc', 'base_link', 'a_frame_of_16_ch'])
def test_relay_sends_the_nodes_sizes_with_the_input_header(frame_id: str) -> None:
    """Per wheel-speed message: one message per output topic, each the node's size."""
    wheel_speeds = encode_wheel_quad(_RECORD.stamp_ns, frame_id, (1.0, 2.0, 3.0, 4.0))
    header = wheel_speeds[:16 + len(frame_id) + 1]
    relayed = [header + tail for tail in _tails(len(frame_id) + 1)]
    node = OutputEncoder().encode(_RECORD, frame_id)
    assert len(relayed) == len(OUTPUTS)
    assert [len(data) for data in relayed] == [len(data) for data in node]
    assert all(data[:len(header)] == item[:len(header)]
               for data, item in zip(relayed, node, strict=True))


def test_the_lean_relay_has_the_nodes_wait_set(ros: Ros) -> None:
    """The relay keeps rclpy's QoS-event handlers; the lean relay, as the node, has none."""
    from bench.relay import LeanRelay, Relay
    from tract_estimator.ros.node import TractEstimatorNode

    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG)])
    relay, lean = Relay(ros.context), LeanRelay(ros.context)
    node = TractEstimatorNode(context=ros.context)
    try:
        assert len(list(relay.waitables)) >= (len(list(relay.publishers))  # per rmw: 1 or 2
                                              + len(list(relay.subscriptions)))
        assert list(lean.waitables) == list(node.waitables) == []
        assert len(list(lean.subscriptions)) == len(list(node.subscriptions))
    finally:
        for target in (relay, lean, node):
            target.destroy_node()
