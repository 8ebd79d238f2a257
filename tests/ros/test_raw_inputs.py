"""The node's serialized inputs: bytes our layout declines go through rclpy; garbage is counted."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message
from tract_estimator_msgs.msg import EngineTorque, GearState, WheelSpeeds

from tract_estimator.messages.cdr import (
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.ros import conversions
from tract_estimator.ros.conversions import RAW_INPUTS, InputDecodeError, wheel_speed_sample
from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.runtime import GearSample, InputName, TorqueSample, WheelSpeedSample

from .harness import RWD_CONFIG, Probe, Ros, wait_until

T0_NS = 5_000_000_000_000
SPEEDS = (25.0, 25.0, 25.5, 25.5)


def _start(ros: Ros) -> tuple[TractEstimatorNode, Probe]:
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG)])
    node = TractEstimatorNode(context=ros.context)
    probe = ros.probe()
    ros.spin(node, probe.node)
    assert wait_until(probe.connected), 'probe did not match the node'
    return node, probe


def _torque_and_gear(node: TractEstimatorNode, probe: Probe, stamp_ns: int) -> None:
    stats = node.estimator.stats
    before = {name: stats[name].received for name in (InputName.ENGINE_TORQUE, InputName.GEAR)}
    probe.torque_pub.publish(encode_engine_torque(stamp_ns, 'base_link', 150.0))
    probe.gear_pub.publish(encode_gear_state(stamp_ns, 'base_link', 1))
    assert wait_until(lambda: all(stats[name].received > count
                                  for name, count in before.items()))


def test_own_types_are_taken_raw_standard_types_as_messages(ros: Ros,
                                                            tmp_path: Path) -> None:
    """Inputs in the estimator's own types are raw subscriptions; a Float64 torque is typed."""
    config = tmp_path / 'rwd.yaml'
    config.write_text(RWD_CONFIG.read_text(encoding='utf-8').rstrip('\n') + (
        '\n    inputs:\n      engine_torque:\n        type: std_msgs/msg/Float64\n'),
        encoding='utf-8')
    ros.init(['test', '--ros-args', '--params-file', str(config)])
    node = TractEstimatorNode(context=ros.context)
    raw = {subscription.topic_name.rsplit('/', 1)[-1]: subscription.raw
           for subscription in node.subscriptions}
    assert raw == {'engine_torque': False, 'gear': True, 'wheel_speeds': True}
    assert {RAW_INPUTS[name].message_type for name in InputName} == {
        EngineTorque, GearState, WheelSpeeds}
    node.destroy_node()


def test_fixed_layout_reads_rmw_padded_bytes_without_rclpy(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Our bytes padded to 4 as rmw_fastrtps delivers them never reach deserialize_message."""
    def refuse(*_arguments: object) -> None:
        raise AssertionError('deserialize_message called')

    monkeypatch.setattr(conversions, 'deserialize_message', refuse)
    data = encode_gear_state(7, 'base', 3)
    padded = data + b'\x00' * (-len(data) % 4)
    assert RAW_INPUTS[InputName.GEAR].to_sample(padded, 99) == (GearSample(7, 3), 'base')
    assert RAW_INPUTS[InputName.ENGINE_TORQUE].to_sample(
        encode_engine_torque(0, '', -2.5), 99) == (TorqueSample(99, -2.5), '')
    for frame_id in ('', 'a', 'ab', 'abc', 'odom', 'frame', 'camera', 'lidar_0'):
        for name, data, sample in (
                (InputName.ENGINE_TORQUE, encode_engine_torque(7, frame_id, 1.5),
                 TorqueSample(7, 1.5)),
                (InputName.GEAR, encode_gear_state(7, frame_id, -1), GearSample(7, -1)),
                (InputName.WHEEL_SPEEDS, encode_wheel_quad(7, frame_id, SPEEDS),
                 WheelSpeedSample(7, SPEEDS))):
            # Whatever the trailing padding holds (rmw_fastrtps sends zeros).
            padded = data + b'\xa5' * (-len(data) % 4)
            assert RAW_INPUTS[name].to_sample(padded, 99) == (sample, frame_id), (name, frame_id)


def test_bytes_the_layout_declines_give_rclpys_sample() -> None:
    """Bytes with more trailing data than padding: rclpy's sample; too short: one error."""
    data = encode_wheel_quad(0, 'odom', SPEEDS)
    trailing = data + b'\x00' * 8  # more than padding: our layout declines, rclpy reads
    raw = RAW_INPUTS[InputName.WHEEL_SPEEDS]
    assert raw.codec.decode_fields(trailing) is None
    assert raw.to_sample(trailing, 42) == (WheelSpeedSample(42, SPEEDS), 'odom')
    with pytest.raises(InputDecodeError, match=r'wheel_speeds: 12 bytes that are not a '
                                               r'tract_estimator_msgs/msg/WheelSpeeds'):
        raw.to_sample(data[:12], 42)


def test_node_answers_declined_bytes_and_counts_garbage(ros: Ros) -> None:
    """Over DDS: bytes only rclpy reads are answered; truncated ones are one counted error."""
    node, probe = _start(ros)
    _torque_and_gear(node, probe, T0_NS)
    good = encode_wheel_quad(T0_NS + 1, 'odom', SPEEDS)
    probe.speeds_pub.publish(good + b'\x00' * 8)
    loads, state, cap = probe.wait_outputs(T0_NS + 1)
    assert state.status == 0
    assert {loads.header.frame_id, state.header.frame_id, cap.header.frame_id} == {'odom'}
    activity = node._diagnostics.activity[InputName.WHEEL_SPEEDS]
    last_receipt_ns = activity.last_receipt_ns
    probe.speeds_pub.publish(good[:20])
    assert wait_until(lambda: node._diagnostics.callback_errors == 1)
    # Not a message: no input received (its age in /diagnostics is that of the last message;
    # the rate counts with it, and a period's report resets only the count).
    assert activity.last_receipt_ns == last_receipt_ns
    probe.speeds_pub.publish(encode_wheel_quad(T0_NS + 2, 'odom', SPEEDS))
    again = probe.wait_outputs(T0_NS + 2)
    assert again[0].front_left == loads.front_left
    assert node._diagnostics.callback_errors == 1
    assert node.estimator.stats[InputName.WHEEL_SPEEDS].received == 2


def test_a_stamp_before_1970_is_answered_as_rclpy_messages_were(ros: Ros) -> None:
    """A negative stamp (sec -1) is read by rclpy and the outputs carry it, as before raw CDR."""
    node, probe = _start(ros)
    stamp_ns = -1_000  # sec -1, nanosec 999_999_000
    codec = RAW_INPUTS[InputName.WHEEL_SPEEDS].codec
    data = codec.encode(stamp_ns, 'odom', SPEEDS, check_stamp=False)
    assert codec.decode_fields(data) is None  # not a ROS Time: left to rclpy
    probe.speeds_pub.publish(data)
    outputs = probe.wait_outputs(stamp_ns)
    assert {(msg.header.stamp.sec, msg.header.stamp.nanosec) for msg in outputs} == {
        (-1, 999_999_000)}
    state = outputs[1]
    assert state.status != 0  # no torque or gear yet: STALE
    assert node._diagnostics.callback_errors == 0


@settings(max_examples=300, deadline=None)
@given(frame_id=st.text(max_size=12), values=st.tuples(*[st.floats(allow_nan=False)] * 4),
       stamp_ns=st.integers(min_value=0, max_value=2**31 * 10**9 - 1),
       cut=st.integers(min_value=-8, max_value=8), flips=st.lists(
           st.tuples(st.integers(min_value=0, max_value=80), st.integers(1, 255)), max_size=3))
def test_raw_sample_is_the_typed_sample_on_any_bytes(frame_id: str,
                                                    values: tuple[float, float, float, float],
                                                    stamp_ns: int, cut: int,
                                                    flips: list[tuple[int, int]]) -> None:
    """On damaged WheelSpeeds bytes: the sample and frame id rclpy's message gives, or an error.

    The error comes exactly when rclpy cannot read the bytes either.
    """
    data = bytearray(encode_wheel_quad(stamp_ns, frame_id, values))
    for position, mask in flips:
        if position < len(data):
            data[position] ^= mask
    damaged = bytes(data[:cut] if cut < 0 else data + b'\x00' * cut)
    raw = RAW_INPUTS[InputName.WHEEL_SPEEDS]
    try:
        message = deserialize_message(damaged, raw.message_type)
    except Exception:  # noqa: BLE001 -- whatever rclpy raises, ours must refuse too
        with pytest.raises(InputDecodeError):
            raw.to_sample(damaged, 42)
        return
    sample, frame = raw.to_sample(damaged, 42)
    expected = wheel_speed_sample(message, 42)
    assert isinstance(sample, WheelSpeedSample)
    assert frame == message.header.frame_id
    assert sample.stamp_ns == expected.stamp_ns
    assert [struct.pack('<d', value) for value in sample.wheel_speeds_radps] == [
        struct.pack('<d', value) for value in expected.wheel_speeds_radps]
