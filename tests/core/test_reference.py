"""The worked examples of Gillespie ch. 2, reproduced within 0.5 %."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from numpy.testing import assert_allclose

from tests.core.vehicles import gillespie_fwd, gillespie_rwd
from tract_estimator.core.driveline import (
    GearModel,
    ideal_tractive_force_n,
    rotating_mass_kg,
    wheel_speed_radps,
)
from tract_estimator.core.limits import LimitReason, traction_limit
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import (
    AxleType,
    Differential,
    DrivetrainParams,
    Layout,
    TractionParams,
    VehicleParams,
)
from tract_estimator.core.steady_state import steady_state_limits
from tract_estimator.core.units import (
    METRE_PER_INCH,
    NEWTON_METRE_PER_FOOT_POUND,
    NEWTON_METRE_PER_INCH_POUND,
    STANDARD_GRAVITY_MPS2,
    ft_lb_per_deg_to_nm_per_rad,
    lbf_to_n,
    mps_to_mph,
    n_to_lbf,
    weight_lbf_to_mass_kg,
)

BOOK_TOLERANCE = 5e-3
"""Relative tolerance on the book's figures, which it rounds to three or four digits."""


@pytest.mark.parametrize(
    ('params', 'weight_lbf', 'rear_lbf', 'inches', 'roll_ft_lb_per_deg', 'final_drive'),
    [
        (gillespie_rwd(), 3950.0, 1850.0, (108.0, 21.0, 59.0, 13.0), (1150.0, 280.0), 2.90),
        (gillespie_fwd(), 3100.0, 1150.0, (105.0, 19.0, 60.0, 12.59), (950.0, 620.0), 3.70),
    ],
)
def test_the_example_files_are_the_books_cars(
        params: TractionParams, weight_lbf: float, rear_lbf: float,
        inches: tuple[float, float, float, float], roll_ft_lb_per_deg: tuple[float, float],
        final_drive: float) -> None:
    """config/gillespie_*.yaml hold the book's W, L, h, t, r, K_phi and N_f, converted to SI."""
    vehicle = params.vehicle
    wheelbase_in, height_in, track_in, radius_in = inches
    assert_allclose(vehicle.mass_kg, weight_lbf_to_mass_kg(weight_lbf), rtol=1e-5)
    assert_allclose([vehicle.wheelbase_m, vehicle.cg_height_m, vehicle.track_front_m,
                     vehicle.track_rear_m, vehicle.tire_radius_m],
                    [length * METRE_PER_INCH for length in
                     (wheelbase_in, height_in, track_in, track_in, radius_in)], rtol=1e-5)
    assert_allclose(vehicle.cg_to_front_axle_m,
                    wheelbase_in * rear_lbf / weight_lbf * METRE_PER_INCH, rtol=1e-5)
    assert_allclose([vehicle.roll_stiffness_front_nm_per_rad,
                     vehicle.roll_stiffness_rear_nm_per_rad],
                    [ft_lb_per_deg_to_nm_per_rad(value) for value in roll_ft_lb_per_deg],
                    rtol=1e-5)
    assert_allclose(params.drivetrain.final_drive_ratio, final_drive)
    assert params.road.friction_coefficient == 0.62


@pytest.mark.parametrize(
    ('name', 'params', 'force_lbf', 'accel_g'),
    [
        ('rwd open (2-23)', gillespie_rwd(), 1201.0, 0.304),
        ('rwd locked (2-24)', gillespie_rwd(rear_differential=Differential.LOCKED), 1305.0,
         0.330),
        ('fwd independent (2-26)', gillespie_fwd(), 1087.0, 0.3506),
    ],
)
def test_maximum_tractive_force(name: str, params: TractionParams, force_lbf: float,
                                accel_g: float) -> None:
    """F_xmax and a_x = F_xmax / M of the book's two cars (eqs 2-23, 2-24, 2-26)."""
    model = VehicleModel.from_params(params)
    result = steady_state_limits(model)
    assert_allclose(n_to_lbf(result.limit.force_n), force_lbf, rtol=BOOK_TOLERANCE, err_msg=name)
    assert_allclose(result.max_accel_mps2 / STANDARD_GRAVITY_MPS2, accel_g, rtol=BOOK_TOLERANCE)


def test_accelerations_in_feet() -> None:
    """The book's 9.79, 10.64 and 11.29 ft/s^2."""
    cases = [(gillespie_rwd(), 9.79), (gillespie_rwd(rear_differential=Differential.LOCKED),
                                       10.64), (gillespie_fwd(), 11.29)]
    for params, accel_ftps2 in cases:
        accel = steady_state_limits(VehicleModel.from_params(params)).max_accel_mps2
        assert_allclose(accel / 0.3048, accel_ftps2, rtol=BOOK_TOLERANCE)


def test_rwd_open_differential_terms() -> None:
    """Numerator 1147 lb, transfer -12.1 %, lateral shift +7.6 %, open diff loses 104 lb."""
    params = gillespie_rwd()
    vehicle = params.vehicle
    mu = params.road.friction_coefficient
    numerator = mu * vehicle.weight_n * vehicle.cg_to_front_axle_m / vehicle.wheelbase_m
    assert_allclose(n_to_lbf(numerator), 1147.0, rtol=BOOK_TOLERANCE)
    assert_allclose(mu * vehicle.cg_height_m / vehicle.wheelbase_m, 0.121, rtol=BOOK_TOLERANCE)
    roll_share = vehicle.roll_stiffness_front_nm_per_rad / (
        vehicle.roll_stiffness_front_nm_per_rad + vehicle.roll_stiffness_rear_nm_per_rad)
    lateral = (2 * mu * vehicle.tire_radius_m * roll_share
               / (params.drivetrain.final_drive_ratio * vehicle.track_rear_m))
    assert_allclose(lateral, 0.0758, rtol=BOOK_TOLERANCE)
    open_limit = traction_limit(VehicleModel.from_params(params))
    locked_limit = traction_limit(VehicleModel.from_params(
        gillespie_rwd(rear_differential=Differential.LOCKED)))
    assert_allclose(n_to_lbf(locked_limit.force_n - open_limit.force_n), 104.0, rtol=0.02)
    assert open_limit.limited_by == 'rear_right'
    assert open_limit.reason is LimitReason.WHEEL_FRICTION


def test_open_differential_loses_more_on_higher_friction() -> None:
    """The book: the open differential's loss grows with the friction coefficient."""
    open_model = VehicleModel.from_params(gillespie_rwd())
    locked_model = VehicleModel.from_params(gillespie_rwd(rear_differential=Differential.LOCKED))
    losses = [traction_limit(locked_model, friction_coefficient=mu).force_n
              - traction_limit(open_model, friction_coefficient=mu).force_n
              for mu in (0.3, 0.62, 0.9, 1.2)]
    assert losses == sorted(losses)
    assert losses[0] > 0.0


def test_fwd_does_no_better_than_rwd_in_proportion() -> None:
    """63 % of the weight on the drive axle, yet a_x barely above the rear-drive car's."""
    fwd = gillespie_fwd()
    share = fwd.vehicle.cg_to_rear_axle_m / fwd.vehicle.wheelbase_m
    assert_allclose(share, 0.63, atol=0.005)
    fwd_accel = steady_state_limits(VehicleModel.from_params(fwd)).max_accel_mps2
    rwd_accel = steady_state_limits(VehicleModel.from_params(gillespie_rwd())).max_accel_mps2
    assert fwd_accel / rwd_accel < share / (1 - 0.47)


def _book_2500lb_car() -> tuple[VehicleParams, DrivetrainParams]:
    """The 2500 lb car of the eq 2-9 examples: 201 ft-lb, N_f 2.92, r 12.59 in."""
    vehicle = VehicleParams(
        mass_kg=2500 * 0.45359237, wheelbase_m=2.6, cg_to_front_axle_m=1.1, cg_height_m=0.5,
        track_front_m=1.45, track_rear_m=1.45, tire_radius_m=12.59 * METRE_PER_INCH,
        roll_stiffness_front_nm_per_rad=50_000.0, roll_stiffness_rear_nm_per_rad=30_000.0,
        wheel_inertia_kgm2=0.0)
    drivetrain = DrivetrainParams(
        layout=Layout.RWD, front_axle=AxleType.INDEPENDENT, rear_axle=AxleType.SOLID,
        front_differential=Differential.OPEN, rear_differential=Differential.OPEN,
        torque_bias_ratio=1.0, front_torque_fraction=0.0,
        gear_ratios=(4.28, 2.5, 1.6, 1.2, 1.0),
        gear_efficiencies=(0.966 * 0.99, 0.96, 0.96, 0.97, 0.99 * 0.97),
        reverse_ratio=3.5, reverse_efficiency=0.95, final_drive_ratio=2.92,
        engine_inertia_kgm2=0.0, driveshaft_inertia_kgm2=0.0)
    return vehicle, drivetrain


@pytest.mark.parametrize(
    ('gear', 'force_lbf', 'wheel_radps', 'speed_ftps', 'speed_mph'),
    [(1, 2290.0, 36.87, 38.7, 26.4), (5, 537.0, 157.8, 165.0, 113.0)],
)
def test_tractive_effort_and_road_speed(gear: int, force_lbf: float, wheel_radps: float,
                                        speed_ftps: float, speed_mph: float) -> None:
    """Eq 2-9 with inertia neglected and eq 2-8a at peak torque, 201 ft-lb at 4400 rpm."""
    vehicle, drivetrain = _book_2500lb_car()
    model = VehicleModel.from_params(TractionParams(vehicle=vehicle, drivetrain=drivetrain))
    gear_state = model.gear(gear)
    torque_nm = 201.0 * NEWTON_METRE_PER_FOOT_POUND
    force = ideal_tractive_force_n(torque_nm, gear_state, vehicle.tire_radius_m)
    assert_allclose(n_to_lbf(force), force_lbf, rtol=BOOK_TOLERANCE)
    engine_radps = 4400.0 * 2.0 * math.pi / 60.0
    wheel = wheel_speed_radps(engine_radps, gear_state.overall_ratio)
    assert_allclose(wheel, wheel_radps, rtol=BOOK_TOLERANCE)
    speed_mps = wheel * vehicle.tire_radius_m
    assert_allclose(speed_mps / 0.3048, speed_ftps, rtol=BOOK_TOLERANCE)
    assert_allclose(mps_to_mph(speed_mps), speed_mph, rtol=BOOK_TOLERANCE)


def test_effective_weight_of_rotating_parts() -> None:
    """360.2 in-lb-s^2 reflected through r = 12.59 in is 2.27 lb-s^2/in, i.e. 877 lb."""
    vehicle, drivetrain = _book_2500lb_car()
    overall = 4.28 * 2.92
    # Put the book's whole first-gear bracket into the engine term: (I_e + I_t) N_tf^2.
    bracket_kgm2 = 360.2 * NEWTON_METRE_PER_INCH_POUND
    drivetrain = replace(drivetrain, engine_inertia_kgm2=bracket_kgm2 / overall**2)
    mass = rotating_mass_kg(vehicle, drivetrain, overall)
    effective_weight_lbf = n_to_lbf(mass * STANDARD_GRAVITY_MPS2)
    assert_allclose(effective_weight_lbf, 877.0, rtol=BOOK_TOLERANCE)
    assert_allclose(effective_weight_lbf / 2500.0, 0.35, atol=0.005)


def test_non_driven_wheels_add_27_lb() -> None:
    """Wheels of 0.626 kg m^2 each on the undriven axle add the book's 27 lb (1 %)."""
    vehicle, drivetrain = _book_2500lb_car()
    per_wheel = 27.0 / 2 * 12.59**2 / 386.09 * NEWTON_METRE_PER_INCH_POUND
    params = TractionParams(vehicle=replace(vehicle, wheel_inertia_kgm2=per_wheel),
                            drivetrain=drivetrain)
    model = VehicleModel.from_params(params)
    added_lbf = n_to_lbf((model.translating_mass_kg - vehicle.mass_kg) * STANDARD_GRAVITY_MPS2)
    assert_allclose(added_lbf, 27.0, rtol=BOOK_TOLERANCE)
    assert_allclose(per_wheel, 0.626, atol=0.001)


def test_torque_cap_puts_the_limit_on_the_ground() -> None:
    """The cap, fed back through eq 2-9 at the limit acceleration, gives exactly F_xmax."""
    model = VehicleModel.from_params(gillespie_rwd())
    result = steady_state_limits(model)
    for gear, cap in enumerate(result.torque_caps_nm, start=1):
        state: GearModel = model.gear(gear)
        ground = (ideal_tractive_force_n(cap, state, model.tire_radius_m)
                  - state.rotating_mass_kg * result.max_accel_mps2)
        assert_allclose(ground, result.limit.force_n, rtol=1e-12)
        assert cap > result.limit.force_n * model.tire_radius_m / (
            state.overall_ratio * state.efficiency)


def test_units_round_trip() -> None:
    """Pound-force conversions are exact inverses."""
    assert_allclose(n_to_lbf(lbf_to_n(1201.0)), 1201.0, rtol=1e-15)
