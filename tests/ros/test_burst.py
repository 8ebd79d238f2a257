"""A 1 kHz burst of wheel speeds: one output per input, none lost, none reordered."""

from __future__ import annotations

import itertools
import time

from rclpy.qos import ReliabilityPolicy

from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.runtime import InputName

from .harness import RWD_CONFIG, Ros, wait_until

COUNT = 1000
PERIOD_NS = 1_000_000
T0_NS = 3_000_000_000_000
INPUT_DEPTH = 1000
"""The node's default input depth (100) loses a few samples when this test shares two cores
with three others; the standard qos_overrides parameter deepens it to the whole burst."""


def test_burst_of_1000_at_1khz_gives_1000_outputs_in_order(ros: Ros) -> None:
    """1000 wheel-speed messages at 1 kHz give 1000 of each output, stamps strictly rising."""
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG), '-p',
              f'qos_overrides./wheel_speeds.subscription.depth:={INPUT_DEPTH}'])
    node = TractEstimatorNode(context=ros.context)
    [subscription] = [sub for sub in node.subscriptions if sub.topic_name == '/wheel_speeds']
    assert subscription.qos_profile.depth == INPUT_DEPTH
    assert subscription.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    probe = ros.probe()
    ros.spin(node)
    ros.spin(probe.node)  # its own executor thread, so receiving never slows the node
    assert wait_until(probe.connected)
    probe.publish_inputs(stamp_ns=T0_NS, torque_nm=100.0, gear=2)
    assert wait_until(lambda: node.estimator.stats[InputName.GEAR].received == 1)
    start = time.perf_counter()
    for index in range(COUNT):
        # Sleep rather than busy-wait: a spinning loop would hold the GIL from the node.
        delay = start + index * 1e-3 - time.perf_counter()
        if delay > 0.0:
            time.sleep(delay)
        stamp_ns = T0_NS + index * PERIOD_NS
        if index % 100 == 0:  # keep torque and gear well within their timeouts (by stamps)
            probe.publish_inputs(stamp_ns=stamp_ns, torque_nm=100.0, gear=2)
        probe.publish_inputs(stamp_ns=stamp_ns, speeds_radps=(25.0, 25.0, 25.5, 25.5))
    wait_until(lambda: min(len(probe.wheel_loads), len(probe.traction_state),
                           len(probe.torque_cap)) >= COUNT, timeout_s=5.0)
    time.sleep(0.1)
    taken = node.estimator.stats[InputName.WHEEL_SPEEDS].received
    for received in (probe.wheel_loads, probe.traction_state, probe.torque_cap):
        stamps = [msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                  for msg in received]
        assert len(stamps) == COUNT, f'{len(stamps)} outputs; the node took {taken} inputs'
        assert all(later > earlier for earlier, later in itertools.pairwise(stamps))
    assert taken == COUNT
    assert all(msg.status == 0 for msg in probe.traction_state)
