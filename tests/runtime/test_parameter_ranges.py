"""Inside the parameter ranges every output is finite; outside them nothing non-finite is OK."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.core.vehicles import gillespie_rwd
from tract_estimator.core.estimate import Estimate
from tract_estimator.core.friction import SETTING_RANGES, FrictionMode, FrictionSettings
from tract_estimator.core.limits import LimitReason
from tract_estimator.core.params import (
    CG_SHARE_OF_WHEELBASE,
    AxleType,
    Differential,
    DrivetrainParams,
    Layout,
    RoadParams,
    TractionParams,
    VehicleParams,
)
from tract_estimator.core.ranges import (
    DRIVETRAIN_RANGES,
    ESTIMATOR_RANGES,
    MAX_FORWARD_GEARS,
    ROAD_RANGES,
    VEHICLE_RANGES,
    Range,
)
from tract_estimator.runtime import (
    Estimator,
    EstimatorSettings,
    GearSample,
    Status,
    TorqueSample,
    WheelSpeedSample,
)
from tract_estimator.runtime.finite import non_finite_values


def _within(draw: st.DrawFn, allowed: Range) -> float:
    """Any value of the range, its bounds included (hypothesis tries them first)."""
    return draw(st.floats(allowed.low, allowed.high))


@st.composite
def accepted_params(draw: st.DrawFn) -> TractionParams:
    """Any vehicle, drivetrain and road the ranges and the relational checks accept."""
    vehicle = {name: _within(draw, allowed) for name, allowed in VEHICLE_RANGES.items()}
    # The CG strictly inside the wheelbase; at least one axle resisting roll.
    low, high = CG_SHARE_OF_WHEELBASE
    vehicle['cg_to_front_axle_m'] = vehicle['wheelbase_m'] * draw(st.floats(low, high))
    if vehicle['roll_stiffness_front_nm_per_rad'] + vehicle['roll_stiffness_rear_nm_per_rad'] == 0:
        vehicle['roll_stiffness_rear_nm_per_rad'] = VEHICLE_RANGES[
            'roll_stiffness_rear_nm_per_rad'].high
    count = draw(st.integers(1, MAX_FORWARD_GEARS))
    drivetrain: dict[str, object] = {
        name: _within(draw, allowed) for name, allowed in DRIVETRAIN_RANGES.items()}
    for name in ('gear_ratios', 'gear_efficiencies'):
        drivetrain[name] = tuple(draw(st.lists(
            st.floats(DRIVETRAIN_RANGES[name].low, DRIVETRAIN_RANGES[name].high),
            min_size=count, max_size=count)))
    return TractionParams(
        vehicle=VehicleParams(**vehicle),
        drivetrain=DrivetrainParams(
            layout=draw(st.sampled_from([*Layout])),
            front_axle=draw(st.sampled_from([*AxleType])),
            rear_axle=draw(st.sampled_from([*AxleType])),
            front_differential=draw(st.sampled_from([*Differential])),
            rear_differential=draw(st.sampled_from([*Differential])),
            **drivetrain),  # type: ignore[arg-type]
        road=RoadParams(**{name: _within(draw, allowed)
                           for name, allowed in ROAD_RANGES.items()}))


@st.composite
def accepted_friction(draw: st.DrawFn) -> FrictionSettings:
    """Any friction-estimate tuning its ranges and relations accept, in either mode."""
    values = {name: draw(st.floats(low, high)) for name, low, high in SETTING_RANGES}
    # The peak-identification filter faster than the observer's; a peak slip above the least.
    low = dict((name, bound) for name, bound, _high in SETTING_RANGES)
    values['time_constant_s'] = max(values['time_constant_s'], 2 * low['time_constant_s'])
    values['identification_time_constant_s'] = draw(st.floats(
        low['identification_time_constant_s'], values['time_constant_s'], exclude_max=True))
    values['peak_slip'] = max(values['peak_slip'], values['min_peak_slip'] + 0.01)
    return FrictionSettings(mode=draw(st.sampled_from([*FrictionMode])), **values)


@st.composite
def accepted_settings(draw: st.DrawFn) -> EstimatorSettings:
    """Any estimator settings within their ranges, the friction estimate's included."""
    settings = EstimatorSettings(friction=draw(accepted_friction()), **{
        name: _within(draw, allowed) for name, allowed in ESTIMATOR_RANGES.items()})
    assert settings.problems() == []
    return settings


def test_every_setting_and_parameter_has_a_range() -> None:
    """Each numeric field of the parameter dataclasses and the settings has one range."""
    for dataclass_type, ranges in ((VehicleParams, VEHICLE_RANGES),
                                   (RoadParams, ROAD_RANGES),
                                   (EstimatorSettings, ESTIMATOR_RANGES)):
        assert [item.name for item in fields(dataclass_type)
                if item.name != 'friction'] == list(ranges)
    assert [item.name for item in fields(FrictionSettings) if item.name != 'mode'] == [
        name for name, _low, _high in SETTING_RANGES]
    numeric = [item.name for item in fields(DrivetrainParams)
               if item.name not in ('layout', 'front_axle', 'rear_axle', 'front_differential',
                                    'rear_differential')]
    assert numeric == list(DRIVETRAIN_RANGES)
    for ranges in (VEHICLE_RANGES, DRIVETRAIN_RANGES, ROAD_RANGES, ESTIMATOR_RANGES):
        for allowed in ranges.values():
            assert math.isfinite(allowed.low) and allowed.low < allowed.high
            assert allowed.why


@settings(max_examples=300, deadline=None)
@given(params=accepted_params(), estimator_settings=accepted_settings(), data=st.data())
def test_accepted_parameters_give_finite_ok_outputs(params: TractionParams,
                                                    estimator_settings: EstimatorSettings,
                                                    data: st.DataObject) -> None:
    """Any parameter set within the ranges gives finite, OK outputs for plausible inputs."""
    estimator = Estimator(params, estimator_settings)
    torque_limit = estimator_settings.max_abs_torque_nm
    speed_limit = estimator_settings.max_abs_wheel_speed_radps
    torque = data.draw(st.floats(-torque_limit, torque_limit), label='torque_nm')
    gear = data.draw(st.sampled_from(sorted(estimator.model.gears)), label='gear')
    speeds = tuple(data.draw(st.lists(st.floats(-speed_limit, speed_limit), min_size=4,
                                      max_size=4), label='wheel_speeds_radps'))
    assert estimator.on_engine_torque(TorqueSample(0, torque))
    assert estimator.on_gear(GearSample(0, gear))
    output = estimator.on_wheel_speeds(WheelSpeedSample(0, speeds))  # type: ignore[arg-type]
    estimate = output.estimate
    if estimate.limit.reason is LimitReason.WHEEL_LIFT and estimate.limit.force_n == 0.0:
        # The driven wheels are off the ground (a deceleration or grade the CG height turns
        # into a full transfer): the core's margin for a force against a zero limit is -inf,
        # the one value that may be infinite, and such an output is INVALID.
        assert non_finite_values(estimate, gear) in ('', 'margin')
        assert math.isfinite(estimate.margin) or output.status is Status.INVALID
        return
    assert non_finite_values(estimate, gear) == '', output.reasons
    assert output.status is Status.OK, output.reasons


def _behind_validation(params: TractionParams, group: str, **values: float) -> TractionParams:
    """A copy of ``params`` with values the ranges refuse, set behind validation's back."""
    part = replace(getattr(params, group))
    for name, value in values.items():
        object.__setattr__(part, name, value)
    copy = replace(params)
    object.__setattr__(copy, group, part)
    return copy


@pytest.mark.parametrize(('group', 'values'), [
    ('vehicle', {'mass_kg': 5e-324}), ('vehicle', {'wheelbase_m': 1e308})])
def test_non_finite_outputs_are_invalid_with_the_fallback_cap(
        group: str, values: dict[str, float]) -> None:
    """The issue's NaN and infinite loads (once status OK) are INVALID with the fallback cap."""
    params = _behind_validation(gillespie_rwd(), group, **values)
    estimator = Estimator(params, EstimatorSettings(fallback_torque_cap_nm=7.0))
    estimator.on_engine_torque(TorqueSample(0, 100.0))
    estimator.on_gear(GearSample(0, 1))
    output = estimator.on_wheel_speeds(WheelSpeedSample(0, (20.0, 20.0, 20.0, 20.0)))
    assert non_finite_values(output.estimate, 1) != ''
    assert output.status is Status.INVALID
    assert output.record.torque_cap_nm == 7.0
    assert any(reason.startswith('outputs: ') and 'not finite' in reason
               for reason in output.reasons)


@pytest.mark.parametrize('field', ['loads', 'drive_force_n', 'margin', 'speed_mps',
                                   'accel_mps2', 'torque_cap_nm', 'slip_ratio'])
def test_each_non_finite_value_is_named(field: str) -> None:
    """Every published value is checked: a NaN in any of them is named."""
    estimator = Estimator(gillespie_rwd())
    estimator.on_engine_torque(TorqueSample(0, 100.0))
    estimator.on_gear(GearSample(0, 1))
    estimate = estimator.on_wheel_speeds(WheelSpeedSample(0, (20.0,) * 4)).estimate
    assert non_finite_values(estimate, 1) == ''
    broken: Estimate
    if field == 'loads':
        broken = replace(estimate, loads=replace(estimate.loads, rear_left_n=math.nan))
    elif field == 'slip_ratio':
        broken = replace(estimate, slip_ratio=(0.0, 0.0, math.inf, 0.0))
    else:
        broken = replace(estimate, **{field: math.nan})  # type: ignore[arg-type]
    assert non_finite_values(broken, 1) == field


def test_the_neutral_cap_may_be_infinite() -> None:
    """In neutral the cap is +inf by design: finite otherwise, not a fault."""
    estimator = Estimator(gillespie_rwd())
    estimator.on_engine_torque(TorqueSample(0, 100.0))
    estimator.on_gear(GearSample(0, 0))
    output = estimator.on_wheel_speeds(WheelSpeedSample(0, (20.0,) * 4))
    assert output.record.torque_cap_nm == math.inf
    assert output.status is Status.OK
    assert non_finite_values(output.estimate, 1) == 'torque_cap_nm'
