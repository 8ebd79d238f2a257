"""Message <-> sample/output conversions, without a running context."""

from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Time
from std_msgs.msg import Header
from tract_estimator_msgs.msg import (
    EngineTorque,
    GearState,
    TorqueCap,
    TractionState,
    WheelLoads,
    WheelSpeeds,
)

from tract_estimator.config.params_file import load_params
from tract_estimator.messages.layouts import time_ns
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.ros.conversions import (
    gear_sample,
    output_messages,
    record_from_messages,
    sample_stamp_ns,
    time_msg,
    torque_sample,
    wheel_speed_sample,
)
from tract_estimator.runtime import (
    Estimator,
    GearSample,
    Status,
    TorqueSample,
    WheelSpeedSample,
)

from .harness import RWD_CONFIG


@pytest.mark.parametrize('nanoseconds',
                         [0, 1, 999_999_999, 1_000_000_000, 1_723_456_789_012_345_678])
def test_stamp_round_trip(nanoseconds: int) -> None:
    """Integer nanoseconds survive builtin_interfaces/Time both ways."""
    assert time_ns(time_msg(nanoseconds)) == nanoseconds


def test_zero_stamp_takes_the_receipt_time() -> None:
    """A zero header stamp is replaced by the receipt time; any other stamp is kept."""
    assert sample_stamp_ns(Header(), 42) == 42
    assert sample_stamp_ns(Header(stamp=Time(sec=3, nanosec=5)), 42) == 3_000_000_005


def test_input_messages_become_samples() -> None:
    """EngineTorque, GearState and WheelSpeeds become samples with their values and stamps."""
    header = Header(stamp=Time(sec=1, nanosec=2))
    assert torque_sample(EngineTorque(header=header, torque_nm=12.5), 0) == TorqueSample(
        1_000_000_002, 12.5)
    assert gear_sample(GearState(header=header, gear=-1), 0) == GearSample(1_000_000_002, -1)
    speeds = WheelSpeeds(header=header, front_left=1.0, front_right=2.0, rear_left=3.0,
                         rear_right=4.0)
    assert wheel_speed_sample(speeds, 0) == WheelSpeedSample(1_000_000_002,
                                                             (1.0, 2.0, 3.0, 4.0))


def test_outputs_carry_the_record_and_infinite_neutral_cap() -> None:
    """Output messages copy the record field by field; neutral publishes an inf cap."""
    estimator = Estimator(load_params(RWD_CONFIG))
    estimator.on_engine_torque(TorqueSample(10, 80.0))
    estimator.on_gear(GearSample(10, 0))
    output = estimator.on_wheel_speeds(WheelSpeedSample(10, (20.0, 20.0, 20.0, 20.0)))
    record = output.record
    messages = output_messages(record, 'odom')
    assert [topic for topic, _ in messages] == list(OUTPUTS)
    by_topic = {topic.topic: message for topic, message in messages}
    for message in by_topic.values():
        assert (time_ns(message.header.stamp), message.header.frame_id) == (10, 'odom')
    loads, state, cap = (by_topic['wheel_loads'], by_topic['traction_state'],
                         by_topic['torque_cap'])
    assert isinstance(loads, WheelLoads) and isinstance(state, TractionState)
    assert isinstance(cap, TorqueCap)
    assert loads.rear_right == output.estimate.loads.rear_right_n
    assert state.status == Status.OK
    assert state.drive_force_n == 0.0
    assert list(state.slip_ratio) == list(output.estimate.slip_ratio)
    assert math.isinf(cap.max_torque_nm)
    assert not cap.active


def test_messages_give_back_the_record() -> None:
    """A record turned into messages and back is the same record, bit for bit."""
    estimator = Estimator(load_params(RWD_CONFIG))
    estimator.on_engine_torque(TorqueSample(10, 250.0))
    estimator.on_gear(GearSample(10, 1))
    record = estimator.on_wheel_speeds(WheelSpeedSample(10, (5.0, 5.0, 9.0, 7.0))).record
    messages = {topic.topic: message for topic, message in output_messages(record, 'b')}
    assert record_from_messages(messages, engine_torque_nm=250.0, gear=1) == record
