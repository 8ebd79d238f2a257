"""Through the node: an input stamped far ahead, and /clock going back, end in STALE."""

from __future__ import annotations

from rosgraph_msgs.msg import Clock
from tract_estimator_msgs.msg import TractionState

from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.runtime import InputName

from .harness import RWD_CONFIG, Probe, Ros, stamp, wait_until

SPEEDS = (24.0, 24.0, 24.0, 24.0)
PERIOD_NS = 10_000_000
T0_NS = 4_000_000_000_000


def _start(ros: Ros, *extra: str) -> tuple[TractEstimatorNode, Probe]:
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG), *extra])
    node = TractEstimatorNode(context=ros.context)
    probe = ros.probe()
    ros.spin(node, probe.node)
    assert wait_until(probe.connected)
    return node, probe


def _torque_and_gear(node: TractEstimatorNode, probe: Probe, stamp_ns: int) -> None:
    stats = node.estimator.stats
    before = stats[InputName.GEAR].received
    probe.publish_inputs(stamp_ns=stamp_ns, torque_nm=150.0, gear=1)
    assert wait_until(lambda: stats[InputName.GEAR].received > before)


def test_a_torque_stamped_1e6_s_ahead_then_silence_goes_stale(ros: Ros) -> None:
    """The issue's first case: rejected as from the future, then STALE after the timeout."""
    node, probe = _start(ros)
    _torque_and_gear(node, probe, T0_NS)
    probe.publish_inputs(stamp_ns=T0_NS, speeds_radps=SPEEDS)
    assert probe.wait_outputs(T0_NS)[1].status == TractionState.STATUS_OK
    torque = node.estimator.stats[InputName.ENGINE_TORQUE]
    probe.publish_inputs(stamp_ns=T0_NS + 1_000_000 * 1_000_000_000, torque_nm=150.0)
    assert wait_until(lambda: torque.rejected == 1)
    assert 'ahead of the newest wheel speeds' in torque.last_rejection
    stamps = [T0_NS + index * PERIOD_NS for index in range(1, 81)]  # 0.8 s of wheel speeds
    for stamp_ns in stamps:
        probe.publish_inputs(stamp_ns=stamp_ns, speeds_radps=SPEEDS)
    states = [probe.wait_outputs(stamp_ns)[1] for stamp_ns in stamps]
    assert all(state.status != TractionState.STATUS_OK for state in states)
    late = [state for stamp_ns, state in zip(stamps, states, strict=True)
            if stamp_ns - T0_NS > 500_000_000]  # beyond the 0.5 s torque timeout
    assert late and all(state.status == TractionState.STATUS_STALE for state in late)
    assert all(cap.max_torque_nm == 0.0 for cap in probe.torque_cap[-len(late):])


def test_clock_back_10_s_then_2_s_without_torque_is_stale(ros: Ros) -> None:
    """The issue's second case, sim time and zero stamps: no OK output after the jump."""
    node, probe = _start(ros, '-p', 'use_sim_time:=true')
    clock_pub = probe.node.create_publisher(Clock, '/clock', 10)
    assert wait_until(lambda: clock_pub.get_subscription_count() > 0)

    def set_clock(now_ns: int) -> None:
        clock_pub.publish(Clock(clock=stamp(now_ns)))
        assert wait_until(lambda: node.get_clock().now().nanoseconds == now_ns)

    set_clock(100_000_000_000)
    _torque_and_gear(node, probe, 0)  # zero stamps: the receipt time, sim time here
    probe.publish_inputs(stamp_ns=0, speeds_radps=SPEEDS)
    assert probe.wait_outputs(100_000_000_000)[1].status == TractionState.STATUS_OK

    after_jump = [90_000_000_000 + index * 50_000_000 for index in range(41)]  # 2 s at 20 Hz
    for now_ns in after_jump:
        set_clock(now_ns)
        probe.publish_inputs(stamp_ns=0, speeds_radps=SPEEDS)
        probe.wait_outputs(now_ns)
    states = [probe.wait_outputs(now_ns)[1] for now_ns in after_jump]
    assert [state.status for state in states] == [TractionState.STATUS_STALE] * len(states)
    assert node.estimator.clock.jumps == 1
    assert node._diagnostics.clock_jumps == 1
