"""Samples from the future and clock jumps: ages restart, dead inputs go STALE."""

from __future__ import annotations

import pytest

from tests.core.vehicles import gillespie_rwd
from tract_estimator.runtime import (
    Estimator,
    EstimatorOutput,
    EstimatorSettings,
    GearSample,
    InputName,
    Status,
    TorqueSample,
    WheelSpeedSample,
)
from tract_estimator.runtime.timing import StampClock

SECOND_NS = 1_000_000_000
PERIOD_NS = 10_000_000
ROLLING = (20.0, 20.0, 21.0, 21.0)
T0_NS = 100 * SECOND_NS
FALLBACK_NM = 3.0


def _estimator() -> Estimator:
    return Estimator(gillespie_rwd(), EstimatorSettings(fallback_torque_cap_nm=FALLBACK_NM))


def _drive(estimator: Estimator, start_ns: int, seconds: float, *, torque: bool
           ) -> list[EstimatorOutput]:
    """Wheel speeds at 100 Hz from ``start_ns`` for ``seconds``, torque and gear too if asked."""
    outputs = []
    for index in range(round(seconds * 100)):
        stamp_ns = start_ns + index * PERIOD_NS
        if torque:
            estimator.on_engine_torque(TorqueSample(stamp_ns, 120.0))
            estimator.on_gear(GearSample(stamp_ns, 2))
        outputs.append(estimator.on_wheel_speeds(WheelSpeedSample(stamp_ns, ROLLING)))
    return outputs


def test_a_torque_from_the_future_is_rejected_and_the_input_goes_stale() -> None:
    """The issue's case: one torque 1e6 s ahead, then silence: STALE after the timeout."""
    estimator = _estimator()
    assert _drive(estimator, T0_NS, 0.2, torque=True)[-1].status is Status.OK
    last_ns = T0_NS + 19 * PERIOD_NS
    assert not estimator.on_engine_torque(TorqueSample(last_ns + 1_000_000 * SECOND_NS, 900.0))
    stats = estimator.stats[InputName.ENGINE_TORQUE]
    assert stats.last_rejection.startswith('stamp 1000000.000 s ahead of the newest wheel speeds')
    outputs = _drive(estimator, last_ns + PERIOD_NS, 2.0, torque=False)
    # The last good torque serves until its timeout (INVALID: the latest was rejected), then
    # STALE with the fallback cap; never OK, never the rejected value.
    assert all(output.status is not Status.OK for output in outputs)
    assert all(output.record.engine_torque_nm == 120.0 for output in outputs)
    stale = [output for output in outputs if output.status is Status.STALE]
    assert stale and all(output.record.torque_cap_nm == FALLBACK_NM for output in stale)
    first_stale_ns = stale[0].record.stamp_ns
    assert first_stale_ns - last_ns == pytest.approx(0.5 * SECOND_NS, abs=PERIOD_NS)
    assert all(output.status is Status.STALE for output in outputs
               if output.record.stamp_ns >= first_stale_ns)


def test_a_gear_from_the_future_is_rejected() -> None:
    """A gear stamped beyond max_future_s ahead is rejected as the torque is."""
    estimator = _estimator()
    _drive(estimator, T0_NS, 0.1, torque=True)
    assert not estimator.on_gear(GearSample(T0_NS + 5 * SECOND_NS, 3))
    output = estimator.on_wheel_speeds(WheelSpeedSample(T0_NS + 10 * PERIOD_NS, ROLLING))
    assert output.status is Status.INVALID
    assert output.record.gear == 2
    assert any('gear: stamp' in reason and 'ahead' in reason for reason in output.reasons)


def test_within_the_tolerance_ahead_is_accepted() -> None:
    """A torque stamped 0.4 s after the newest wheel speeds (tolerance 0.5 s) is taken."""
    estimator = _estimator()
    _drive(estimator, T0_NS, 0.1, torque=True)
    newest_ns = T0_NS + 9 * PERIOD_NS
    assert estimator.on_engine_torque(TorqueSample(newest_ns + 400_000_000, 80.0))
    output = estimator.on_wheel_speeds(WheelSpeedSample(newest_ns + PERIOD_NS, ROLLING))
    assert output.status is Status.OK
    assert output.record.engine_torque_nm == 80.0


def test_samples_ahead_of_the_first_wheel_speeds_are_dropped() -> None:
    """Before any wheel speeds nothing defines now: samples far ahead go at the first ones."""
    estimator = _estimator()
    estimator.on_engine_torque(TorqueSample(T0_NS + 1_000_000 * SECOND_NS, 120.0))
    estimator.on_gear(GearSample(T0_NS, 2))
    output = estimator.on_wheel_speeds(WheelSpeedSample(T0_NS, ROLLING))
    assert output.status is Status.STALE
    assert output.record.torque_cap_nm == FALLBACK_NM
    assert output.reasons[0].startswith('engine_torque: dropped, stamped 1000000.000 s after '
                                        'the wheel speeds')
    assert estimator.clock.jumps == 0


def test_wheel_speeds_jumping_back_restart_the_ages() -> None:
    """The issue's /clock back 10 s: 2 s without torque after it are STALE, none OK."""
    estimator = _estimator()
    assert _drive(estimator, T0_NS, 12.0, torque=True)[-1].status is Status.OK
    back_ns = T0_NS + 2 * SECOND_NS  # 10 s before the newest stamp
    outputs = _drive(estimator, back_ns, 2.0, torque=False)
    assert [output.status for output in outputs] == [Status.STALE] * len(outputs)
    assert all(output.record.torque_cap_nm == FALLBACK_NM for output in outputs)
    assert outputs[0].reasons[0].startswith('engine_torque: dropped, stamped 9.990 s after the '
                                            'wheel speeds (the wheel_speeds stamps went back')
    assert estimator.clock.jumps == 1
    assert estimator.clock.last_jump == 'wheel_speeds stamps went back 9.990 s'


def test_after_a_jump_back_inputs_of_the_new_time_count() -> None:
    """A bag looping: torque and gear stamped on the new time keep the outputs OK."""
    estimator = _estimator()
    _drive(estimator, T0_NS, 3.0, torque=True)
    restart_ns = T0_NS  # the loop starts again
    estimator.on_engine_torque(TorqueSample(restart_ns, 120.0))
    estimator.on_gear(GearSample(restart_ns, 2))
    outputs = _drive(estimator, restart_ns, 1.0, torque=True)
    assert [output.status for output in outputs] == [Status.OK] * len(outputs)
    assert estimator.clock.jumps == 1


def test_a_small_step_back_is_not_a_jump() -> None:
    """Wheel speeds out of order by less than max_future_s are evaluated at their own stamp."""
    estimator = _estimator()
    _drive(estimator, T0_NS, 1.0, torque=True)
    output = estimator.on_wheel_speeds(WheelSpeedSample(T0_NS + 500 * 1_000_000, ROLLING))
    assert output.status is Status.OK
    assert estimator.clock.jumps == 0
    assert estimator.clock.newest_ns == T0_NS + 99 * PERIOD_NS


def test_the_tolerance_is_a_setting() -> None:
    """max_future_s 2 s: a torque 1.5 s ahead is taken, and a 1.5 s step back is no jump."""
    estimator = Estimator(gillespie_rwd(), EstimatorSettings(max_future_s=2.0,
                                                             engine_torque_timeout_s=5.0))
    _drive(estimator, T0_NS, 0.1, torque=True)
    newest_ns = T0_NS + 9 * PERIOD_NS
    assert estimator.on_engine_torque(TorqueSample(newest_ns + 1_500_000_000, 80.0))
    estimator.on_wheel_speeds(WheelSpeedSample(newest_ns - 1_500_000_000, ROLLING))
    assert estimator.clock.jumps == 0


def test_stamp_clock_reports_jumps_and_the_first_stamp() -> None:
    """StampClock: the first stamp and a jump back ask for a drop; a step forward does not."""
    clock = StampClock()
    assert clock.advance(10 * SECOND_NS, 0.5) is not None
    assert clock.advance(11 * SECOND_NS, 0.5) is None
    assert clock.advance(10_600_000_000, 0.5) is None  # 0.4 s back: within the tolerance
    assert clock.newest_ns == 11 * SECOND_NS
    why = clock.advance(5 * SECOND_NS, 0.5)
    assert why == 'the wheel_speeds stamps went back 6.000 s'
    assert (clock.jumps, clock.newest_ns) == (1, 5 * SECOND_NS)
    assert clock.future_problem(5_400_000_000, 0.5) is None
    assert clock.future_problem(6 * SECOND_NS, 0.5) == (
        'stamp 1.000 s ahead of the newest wheel speeds: more than estimator.max_future_s = '
        '0.5 s')
