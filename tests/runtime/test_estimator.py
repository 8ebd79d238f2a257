"""The per-message estimator: status, rejection, timeouts and fallback."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from numpy.testing import assert_allclose

from tests.core.vehicles import gillespie_rwd
from tract_estimator.core.estimate import evaluate
from tract_estimator.runtime import (
    Estimator,
    EstimatorSettings,
    GearSample,
    InputName,
    Status,
    TorqueSample,
    WheelSpeedSample,
)

SECOND_NS = 1_000_000_000
ROLLING = (20.0, 20.0, 21.0, 21.0)


def _ready(settings: EstimatorSettings | None = None) -> Estimator:
    estimator = Estimator(gillespie_rwd(), settings or EstimatorSettings(
        fallback_torque_cap_nm=12.0))
    assert estimator.on_engine_torque(TorqueSample(0, 150.0))
    assert estimator.on_gear(GearSample(0, 2))
    return estimator


def test_stale_before_all_inputs() -> None:
    """Before torque and gear arrive, outputs are STALE with the fallback cap."""
    estimator = Estimator(gillespie_rwd(), EstimatorSettings(fallback_torque_cap_nm=12.0))
    output = estimator.on_wheel_speeds(WheelSpeedSample(0, ROLLING))
    assert output.status is Status.STALE
    assert output.record.torque_cap_nm == 12.0
    assert any('engine_torque: none received yet' in reason for reason in output.reasons)
    assert output.record.gear == 0 and output.record.engine_torque_nm == 0.0


def test_ok_output_is_the_core_evaluation() -> None:
    """With fresh inputs the output is exactly the core's estimate."""
    estimator = _ready()
    output = estimator.on_wheel_speeds(WheelSpeedSample(SECOND_NS // 10, ROLLING))
    expected = evaluate(estimator.model, engine_torque_nm=150.0, gear=2,
                        wheel_speeds_radps=ROLLING)
    assert output.status is Status.OK and output.reasons == ()
    assert output.estimate == expected
    assert output.record.torque_cap_nm == expected.torque_cap_nm
    assert output.record.cap_active is (expected.torque_cap_nm < 150.0)


def test_timeout_makes_output_stale() -> None:
    """A torque older than its timeout at the wheel-speed stamp gives STALE and the fallback."""
    estimator = _ready(EstimatorSettings(engine_torque_timeout_s=0.2, gear_timeout_s=10.0,
                                         fallback_torque_cap_nm=5.0))
    fresh = estimator.on_wheel_speeds(WheelSpeedSample(SECOND_NS // 5, ROLLING))
    assert fresh.status is Status.OK
    old = estimator.on_wheel_speeds(WheelSpeedSample(SECOND_NS // 5 + 1, ROLLING))
    assert old.status is Status.STALE
    assert old.record.torque_cap_nm == 5.0
    assert old.reasons[0].startswith('engine_torque: 0.200 s old, timeout 0.2 s')


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf, 1e6])
def test_rejected_torque_keeps_last_good(bad: float) -> None:
    """A non-finite or implausible torque is INVALID, counted, and the last good one used."""
    estimator = _ready()
    assert not estimator.on_engine_torque(TorqueSample(1, bad))
    output = estimator.on_wheel_speeds(WheelSpeedSample(2, ROLLING))
    assert output.status is Status.INVALID
    assert output.record.engine_torque_nm == 150.0
    stats = estimator.stats[InputName.ENGINE_TORQUE]
    assert stats.rejected == 1 and stats.received == 2
    assert 'torque_nm' in output.reasons[0]
    assert math.isfinite(output.record.torque_cap_nm)


def test_unknown_gear_is_invalid_then_recovers() -> None:
    """A gear the drivetrain does not have is rejected; a good one clears the status."""
    estimator = _ready()
    assert not estimator.on_gear(GearSample(1, 7))
    output = estimator.on_wheel_speeds(WheelSpeedSample(2, ROLLING))
    assert output.status is Status.INVALID and output.record.gear == 2
    assert 'gear = 7: must be -1 (reverse), 0 (neutral) or 1..5' in output.reasons[0]
    assert estimator.on_gear(GearSample(3, 3))
    assert estimator.on_wheel_speeds(WheelSpeedSample(4, ROLLING)).status is Status.OK


@pytest.mark.parametrize('bad', [math.nan, 1e4])
def test_rejected_wheel_speeds(bad: float) -> None:
    """A NaN or implausible wheel speed gives INVALID from the last good speeds."""
    estimator = _ready()
    good = estimator.on_wheel_speeds(WheelSpeedSample(1, ROLLING))
    output = estimator.on_wheel_speeds(WheelSpeedSample(2, (bad, 20.0, 21.0, 21.0)))
    assert output.status is Status.INVALID
    assert output.estimate.speed_mps == good.estimate.speed_mps
    assert estimator.stats[InputName.WHEEL_SPEEDS].rejected == 1


def test_neutral_and_reverse() -> None:
    """Neutral puts no force on the road; reverse drives backwards with its own ratio."""
    estimator = _ready()
    estimator.on_gear(GearSample(1, 0))
    neutral = estimator.on_wheel_speeds(WheelSpeedSample(2, ROLLING))
    assert neutral.estimate.drive_force_n == 0.0 and neutral.estimate.margin == 1.0
    assert neutral.record.torque_cap_nm == math.inf and not neutral.record.cap_active
    estimator.on_gear(GearSample(3, -1))
    reverse = estimator.on_wheel_speeds(WheelSpeedSample(4, (0.0, 0.0, 0.0, 0.0)))
    assert reverse.estimate.drive_force_n < 0.0 and reverse.estimate.limit.force_n < 0.0
    drivetrain = estimator.params.drivetrain
    ratio = drivetrain.reverse_ratio * drivetrain.final_drive_ratio
    assert_allclose(estimator.model.gear(-1).overall_ratio, -ratio)
    assert reverse.record.torque_cap_nm > 0.0


def test_reconfigure_applies_new_friction() -> None:
    """A new friction coefficient changes the limit at once; accepted inputs are kept."""
    estimator = _ready()
    before = estimator.on_wheel_speeds(WheelSpeedSample(1, ROLLING))
    estimator.reconfigure(gillespie_rwd().with_friction(0.31))
    after = estimator.on_wheel_speeds(WheelSpeedSample(2, ROLLING))
    assert after.status is Status.OK
    assert after.record.friction_coefficient == 0.31
    assert after.estimate.limit.force_n < 0.6 * before.estimate.limit.force_n


def test_settings_problems_name_each_setting() -> None:
    """Invalid settings are reported with dotted names."""
    problems = EstimatorSettings(gear_timeout_s=0.0, fallback_torque_cap_nm=math.nan).problems()
    assert problems == ['estimator.gear_timeout_s = 0.0: must be in [0.001, 3600] s',
                        'estimator.fallback_torque_cap_nm = nan: must be in [-100000, 100000] N m']


def test_reconfigure_drops_a_gear_that_no_longer_exists() -> None:
    """Fewer gears after an update: the engaged 5th is dropped and the output is STALE."""
    estimator = _ready()
    estimator.on_gear(GearSample(1, 5))
    params = gillespie_rwd()
    fewer = replace(params, drivetrain=replace(params.drivetrain, gear_ratios=(3.5, 2.1),
                                               gear_efficiencies=(0.95, 0.95)))
    estimator.reconfigure(fewer)
    output = estimator.on_wheel_speeds(WheelSpeedSample(2, ROLLING))
    assert output.status is Status.STALE
    assert output.record.gear == 0
    assert any('gear = 5: must be -1 (reverse), 0 (neutral) or 1..2 (not in the new '
               'configuration)' in reason for reason in output.reasons)
