"""Operating points beyond a launch: engine braking, reverse, bad arguments."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

from tests.core.vehicles import CONFIG_DIR
from tract_estimator.config.params_file import load_params
from tract_estimator.core.errors import OperatingPointError
from tract_estimator.core.estimate import evaluate
from tract_estimator.core.limits import traction_limit
from tract_estimator.core.model import VehicleModel

PICKUP = VehicleModel.from_params(load_params(CONFIG_DIR / 'modern_pickup.yaml'))
ROLLING_5MPS = (12.5, 12.5, 12.5, 12.5)


def test_engine_braking_is_held_to_the_braking_limit() -> None:
    """Engine braking on a slippery road is held to the limit in the braking direction.

    Force, margin and loads use that limit; the cap stays the forward one.
    """
    point = evaluate(PICKUP, engine_torque_nm=-600.0, gear=1, wheel_speeds_radps=ROLLING_5MPS,
                     friction_coefficient=0.2)
    braking = traction_limit(PICKUP, friction_coefficient=0.2, direction=-1, speed_mps=5.0,
                             travel=1)
    forward = evaluate(PICKUP, engine_torque_nm=0.0, gear=1, wheel_speeds_radps=ROLLING_5MPS,
                       friction_coefficient=0.2)
    assert point.drive_force_n < braking.force_n < 0.0
    assert point.limit.direction == -1
    assert_allclose(point.limit.force_n, braking.force_n, rtol=1e-12)
    assert_allclose(point.transmitted_force_n, braking.force_n, rtol=1e-12)
    assert point.margin < 0.0
    assert point.torque_cap_nm == forward.torque_cap_nm


def test_light_engine_braking_keeps_a_margin() -> None:
    """A small negative torque is within the braking limit: margin between 0 and 1."""
    point = evaluate(PICKUP, engine_torque_nm=-20.0, gear=3, wheel_speeds_radps=ROLLING_5MPS)
    assert point.drive_force_n < 0.0
    assert 0.0 < point.margin < 1.0
    assert point.transmitted_force_n == point.drive_force_n


def test_reverse_while_rolling_forward_uses_the_travel_direction() -> None:
    """Reverse engaged at +20 m/s: the limit is computed with road load opposing forward travel."""
    speeds = (50.0, 50.0, 50.0, 50.0)
    point = evaluate(PICKUP, engine_torque_nm=100.0, gear=-1, wheel_speeds_radps=speeds)
    expected = traction_limit(PICKUP, direction=-1, speed_mps=20.0, travel=1)
    assert_allclose(point.limit.force_n, expected.force_n, rtol=1e-12)
    launch = traction_limit(PICKUP, direction=-1, speed_mps=20.0)
    assert point.limit.force_n != launch.force_n


@pytest.mark.parametrize('mu', [math.nan, 0.0, -0.5, 3.0])
def test_friction_out_of_range_is_refused(mu: float) -> None:
    """A friction coefficient outside (0, 2] raises, naming the value."""
    with pytest.raises(OperatingPointError, match=r'friction_coefficient = '):
        evaluate(PICKUP, engine_torque_nm=100.0, gear=1, wheel_speeds_radps=ROLLING_5MPS,
                 friction_coefficient=mu)


def test_slip_floor_must_be_positive() -> None:
    """A zero slip floor would divide by zero at standstill: refused."""
    with pytest.raises(OperatingPointError, match=r'slip_speed_floor_mps = 0\.0'):
        evaluate(PICKUP, engine_torque_nm=0.0, gear=1, wheel_speeds_radps=(0.0,) * 4,
                 slip_speed_floor_mps=0.0)


def test_drive_slip_counts_reverse_wheelspin() -> None:
    """A driven wheel spinning backwards in reverse is drive slip, not negative slip."""
    from tract_estimator.core.slip import drive_slip, slip_ratios

    ratios = slip_ratios((-10.0, -10.0, -15.0, -10.0), 0.4, -4.0)
    rear_driven = (False, False, True, True)
    assert ratios[2] < 0.0
    assert_allclose(drive_slip(ratios, rear_driven, -1), 0.5)
    assert_allclose(drive_slip(ratios, rear_driven, 1), 0.0, atol=1e-12)


@pytest.mark.parametrize('torque_nm', [150.0, -150.0])
def test_driveline_losses_oppose_the_flow_of_power(torque_nm: float) -> None:
    """Driving: T N eta; engine braking: T N / eta; the inverse of eq 2-9 undoes either."""
    from tract_estimator.core.driveline import (
        engine_torque_for_force_nm,
        ideal_tractive_force_n,
        wheel_torque_nm,
    )

    gear = PICKUP.gear(2)
    eta, ratio = gear.efficiency, gear.overall_ratio
    expected = torque_nm * ratio * (eta if torque_nm > 0 else 1.0 / eta)
    assert_allclose(wheel_torque_nm(torque_nm, gear), expected, rtol=1e-15)
    force = ideal_tractive_force_n(torque_nm, gear, PICKUP.tire_radius_m)
    assert_allclose(engine_torque_for_force_nm(force, gear, PICKUP.tire_radius_m, 0.0),
                    torque_nm, rtol=1e-12)


def test_awd_speed_under_engine_braking_takes_the_fastest_wheel() -> None:
    """All-wheel drive: the slowest wheel under drive, the fastest while the engine brakes."""
    awd = VehicleModel.from_params(load_params(CONFIG_DIR / 'modern_awd.yaml'))
    speeds = (30.0, 29.0, 27.0, 28.0)
    radius = awd.tire_radius_m
    driving = evaluate(awd, engine_torque_nm=100.0, gear=2, wheel_speeds_radps=speeds)
    braking = evaluate(awd, engine_torque_nm=-100.0, gear=2, wheel_speeds_radps=speeds)
    assert_allclose(driving.speed_mps, 27.0 * radius)
    assert_allclose(braking.speed_mps, 30.0 * radius)


def test_awd_reverse_drive_takes_the_slowest_wheel() -> None:
    """Reverse with positive torque drives backwards: the slowest wheel, so the spin shows.

    Reverse, +100 N m, wheels -10, -10, -12, -12 rad/s: the speed is -10 r (it was -12 r when
    torque times gear direction was taken for engine braking), and the rear wheels slip.
    """
    awd = VehicleModel.from_params(load_params(CONFIG_DIR / 'modern_awd.yaml'))
    speeds = (-10.0, -10.0, -12.0, -12.0)
    radius = awd.tire_radius_m
    driving = evaluate(awd, engine_torque_nm=100.0, gear=-1, wheel_speeds_radps=speeds)
    assert_allclose(driving.speed_mps, -10.0 * radius)
    assert driving.slip_ratio[2] < -0.1  # the rear wheels spin backwards
    braking = evaluate(awd, engine_torque_nm=-100.0, gear=-1, wheel_speeds_radps=speeds)
    assert_allclose(braking.speed_mps, -12.0 * radius)
    neutral = evaluate(awd, engine_torque_nm=-100.0, gear=0, wheel_speeds_radps=speeds)
    assert_allclose(neutral.speed_mps, -10.0 * radius)
