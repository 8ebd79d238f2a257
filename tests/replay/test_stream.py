"""The per-message offline path: feed and estimate_stream, as a live comparison would use them."""

from __future__ import annotations

from pathlib import Path

from tract_estimator.config.params_file import load_params
from tract_estimator.replay import estimate_stream, feed
from tract_estimator.replay.conversions import InputMessage
from tract_estimator.runtime import (
    Estimator,
    GearSample,
    InputName,
    Status,
    TorqueSample,
    WheelSpeedSample,
)

PARAMS = Path(__file__).resolve().parents[2] / 'config' / 'gillespie_rwd.yaml'
START_NS = 1_000_000_000_000


def _stream() -> list[InputMessage]:
    messages = []
    for step in range(3):
        stamp = START_NS + step * 10_000_000
        messages.append(InputMessage(InputName.ENGINE_TORQUE, stamp, 'b',
                                     TorqueSample(stamp_ns=stamp, torque_nm=100.0 + step)))
        if step == 0:
            messages.append(InputMessage(InputName.GEAR, stamp, 'b',
                                         GearSample(stamp_ns=stamp, gear=1)))
        messages.append(InputMessage(InputName.WHEEL_SPEEDS, stamp, 'b', WheelSpeedSample(
            stamp_ns=stamp, wheel_speeds_radps=(10.0, 10.0, 10.0 + step, 10.0))))
    return messages


def test_the_stream_gives_one_output_per_wheel_speeds_as_feeding_does() -> None:
    """Three steps give three (wheel-speed message, output) pairs, the same as feed one by one."""
    params = load_params(PARAMS)
    streamed = list(estimate_stream(Estimator(params), _stream()))
    estimator = Estimator(params)
    fed = [(message, output) for message in _stream()
           if (output := feed(estimator, message)) is not None]
    assert [message.name for message, _ in streamed] == [InputName.WHEEL_SPEEDS] * 3
    assert [output.record for _, output in streamed] == [output.record for _, output in fed]
    records = [output.record for _, output in streamed]
    assert [record.stamp_ns for record in records] == [START_NS + step * 10_000_000
                                                       for step in range(3)]
    assert all(record.status is Status.OK for record in records)
    assert [record.engine_torque_nm for record in records] == [100.0, 101.0, 102.0]


def test_torque_and_gear_alone_give_no_output() -> None:
    """Inputs other than wheel speeds only update the estimator."""
    estimator = Estimator(load_params(PARAMS))
    assert list(estimate_stream(estimator, _stream()[:2])) == []
