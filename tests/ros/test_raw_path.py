"""The node's compiled per-message path (ros/raw_path.py), without rclpy: bytes in, bytes out."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from tests.core.vehicles import gillespie_rwd
from tract_estimator.messages.cdr import LayoutCodec, encode
from tract_estimator.messages.layouts import LAYOUTS
from tract_estimator.messages.outputs import OUTPUTS, OutputEncoder
from tract_estimator.messages.topics import ENGINE_TORQUE_TYPE, GEAR_STATE_TYPE, WHEEL_SPEEDS_TYPE
from tract_estimator.ros.raw_path import (
    FallbackDecoder,
    InputActivity,
    OutputActivity,
    RawInputPath,
    ReceiptClock,
    Sample,
)
from tract_estimator.runtime import (
    Estimator,
    GearSample,
    Status,
    TorqueSample,
    WheelSpeedSample,
)

_TYPES = (ENGINE_TORQUE_TYPE, GEAR_STATE_TYPE, WHEEL_SPEEDS_TYPE)
_SPEEDS_RADPS = (40.0, 40.1, 41.5, 41.8)


class _Time:
    def __init__(self, nanoseconds: int) -> None:
        self.nanoseconds = nanoseconds


@dataclass
class _ClockHandle:
    """What the path needs of rclpy's rcl clock handle: a context manager and get_now()."""

    now_ns: int = 1_000_000_000
    entered: int = 0

    def __enter__(self) -> _ClockHandle:
        self.entered += 1
        return self

    def __exit__(self, *_: object) -> None:
        self.entered -= 1

    def get_now(self) -> _Time:
        assert self.entered == 1, 'read outside the handle lock'
        return _Time(self.now_ns)


@dataclass
class _Rig:
    estimator: Estimator
    clock: _ClockHandle
    path: RawInputPath
    activity: tuple[InputActivity, InputActivity, InputActivity]
    outputs: OutputActivity
    published: list[tuple[int, bytes]] = field(default_factory=list)
    errors: list[tuple[str, Exception]] = field(default_factory=list)
    clock_back: list[tuple[int, int]] = field(default_factory=list)
    fallback_calls: list[bytes] = field(default_factory=list)


def _rig(*, failing_publisher: int | None = None) -> _Rig:
    estimator = Estimator(gillespie_rwd())
    handle = _ClockHandle()
    activity = (InputActivity(), InputActivity(), InputActivity())
    outputs = OutputActivity()
    published: list[tuple[int, bytes]] = []
    errors: list[tuple[str, Exception]] = []
    clock_back: list[tuple[int, int]] = []
    fallback_calls: list[bytes] = []

    def publisher(index: int) -> Callable[[bytes], object]:
        def publish(data: bytes) -> None:
            if index == failing_publisher:
                raise RuntimeError('publisher gone')
            published.append((index, data))
        return publish

    def refuse(data: bytes, _receipt_ns: int) -> tuple[Sample, str]:
        fallback_calls.append(data)
        raise ValueError(f'{len(data)} bytes that are not a message')

    fallbacks: tuple[FallbackDecoder, FallbackDecoder, FallbackDecoder] = (
        refuse, refuse, refuse)
    clock = ReceiptClock(handle, estimator, lambda back, now: clock_back.append((back, now)),
                         sim_time=True)  # the fake handle's time
    path = RawInputPath(
        estimator=estimator, lock=threading.Lock(), clock=clock,
        codecs=(LayoutCodec(LAYOUTS[_TYPES[0]]), LayoutCodec(LAYOUTS[_TYPES[1]]),
                LayoutCodec(LAYOUTS[_TYPES[2]])),
        fallbacks=fallbacks, activity=activity, outputs=outputs,
        encoder=OutputEncoder(OUTPUTS, check_stamps=False),
        publishers=[publisher(index) for index in range(len(OUTPUTS))],
        on_error=lambda what, err: errors.append((what, err)))
    return _Rig(estimator, handle, path, activity, outputs, published, errors, clock_back,
                fallback_calls)


def _feed(rig: _Rig, stamp_ns: int, *, frame_id: str = 'base_link') -> None:
    rig.path.on_engine_torque(encode(LAYOUTS[_TYPES[0]], stamp_ns, frame_id, (120.0,)))
    rig.path.on_gear(encode(LAYOUTS[_TYPES[1]], stamp_ns, frame_id, (2,)))
    rig.path.on_wheel_speeds(encode(LAYOUTS[_TYPES[2]], stamp_ns, frame_id, _SPEEDS_RADPS))


def test_outputs_are_the_estimators_in_the_encoders_bytes_cap_first() -> None:
    """Each wheel-speed message publishes the Estimator's outputs as OutputEncoder's bytes."""
    rig = _rig()
    reference = Estimator(gillespie_rwd())
    encoder = OutputEncoder(OUTPUTS, check_stamps=False)
    margins = []
    for step in range(5):
        stamp = 2_000_000_000 + step * 10_000_000
        rig.published.clear()
        _feed(rig, stamp)
        reference.on_engine_torque(TorqueSample(stamp, 120.0))
        reference.on_gear(GearSample(stamp, 2))
        expected = reference.on_wheel_speeds(WheelSpeedSample(stamp, _SPEEDS_RADPS))
        assert rig.published == list(enumerate(encoder.encode(expected.record, 'base_link')))
        assert OUTPUTS[rig.published[0][0]].topic == 'torque_cap'
        margins.append(expected.record.margin)
    assert rig.errors == []
    assert rig.outputs.published == 5
    assert rig.outputs.last_output is not None
    assert rig.outputs.last_output.status is Status.OK
    assert rig.outputs.min_margin == min(margins)


def test_receipts_are_counted_on_the_node_clock_and_stamp_zero_stamps() -> None:
    """Each input counts once at the clock's time; a zero stamp takes the receipt time."""
    rig = _rig()
    rig.clock.now_ns = 7_000_000_000
    _feed(rig, 0)
    for activity in rig.activity:
        assert (activity.received_in_period, activity.last_receipt_ns) == (1, 7_000_000_000)
    record = rig.outputs.last_output.record if rig.outputs.last_output else None
    assert record is not None
    assert record.stamp_ns == 7_000_000_000


def test_bytes_neither_decoder_reads_are_an_error_not_an_input() -> None:
    """Undecodable bytes go to the fallback, then on_error; nothing counted or published."""
    rig = _rig()
    rig.path.on_wheel_speeds(b'\x00\x01\x00\x00garbage')
    rig.path.on_engine_torque(b'')
    assert [what for what, _ in rig.errors] == ['wheel_speeds', 'engine_torque']
    assert all(isinstance(err, ValueError) for _, err in rig.errors)
    assert len(rig.fallback_calls) == 2
    assert [activity.received_in_period for activity in rig.activity] == [0, 0, 0]
    assert rig.published == []
    assert rig.outputs.published == 0


def test_a_failing_publisher_is_reported_and_the_path_goes_on() -> None:
    """An exception while publishing reaches on_error; the next message is handled again."""
    rig = _rig(failing_publisher=2)
    _feed(rig, 1_000_000_000)
    _feed(rig, 1_010_000_000)
    assert [what for what, _ in rig.errors] == ['wheel_speeds', 'wheel_speeds']
    assert [index for index, _ in rig.published] == [0, 1, 0, 1]
    assert rig.activity[2].received_in_period == 2


def test_a_clock_that_goes_back_is_reported_once_per_jump() -> None:
    """The node clock going back by more than max_future_s calls on_clock_back with how far."""
    rig = _rig()
    limit_ns = round(rig.estimator.settings.max_future_s * 1e9)
    rig.clock.now_ns = 50_000_000_000
    _feed(rig, 1_000_000_000)
    rig.clock.now_ns -= limit_ns // 2  # within the tolerance: no report
    _feed(rig, 1_010_000_000)
    assert rig.clock_back == []
    before = rig.clock.now_ns
    rig.clock.now_ns = 1_000
    _feed(rig, 1_020_000_000)
    assert rig.clock_back == [(before - 1_000, 1_000)]


def test_publishers_must_match_the_output_topics() -> None:
    """A path with a publisher missing is refused at construction, naming both counts."""
    estimator = Estimator(gillespie_rwd())
    codec = LayoutCodec(LAYOUTS[_TYPES[0]])

    def refuse(data: bytes, _receipt_ns: int) -> tuple[Sample, str]:
        raise ValueError('no')

    with pytest.raises(ValueError, match=f'1 publishers for {len(OUTPUTS)} output topics'):
        RawInputPath(estimator=estimator, lock=threading.Lock(),
                     clock=ReceiptClock(_ClockHandle(), estimator, lambda back, now: None,
                                        sim_time=False),
                     codecs=(codec, codec, codec), fallbacks=(refuse, refuse, refuse),
                     activity=(InputActivity(), InputActivity(), InputActivity()),
                     outputs=OutputActivity(), encoder=OutputEncoder(),
                     publishers=[lambda data: None], on_error=lambda what, err: None)


def test_the_receipt_clock_reads_the_system_time_unless_on_sim_time() -> None:
    """Off sim time it reads time.time_ns, not the handle; follow() switches between the two."""
    handle = _ClockHandle(now_ns=123)
    clock = ReceiptClock(handle, Estimator(gillespie_rwd()), lambda back, now: None,
                         sim_time=False)
    before = time.time_ns()
    now = clock.receipt_ns()
    assert before <= now <= time.time_ns()
    assert not clock.sim_time
    clock.follow(True)
    assert (clock.sim_time, clock.now_ns()) == (True, 123)
    clock.follow(False)
    assert clock.now_ns() >= now
