"""Invariants of the load, limit and cap model over random valid vehicles (hypothesis)."""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from tests.core.vehicles import traction_params
from tract_estimator.core.cap import torque_cap_nm
from tract_estimator.core.limits import LimitReason, traction_limit
from tract_estimator.core.loads import wheel_loads
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.observer import ObserverState
from tract_estimator.core.params import Differential, Layout, TractionParams

EXAMPLES = settings(max_examples=150, deadline=None)


def _with_rear_differential(params: TractionParams, differential: Differential,
                            bias: float = 1.0) -> TractionParams:
    return replace(params, drivetrain=replace(params.drivetrain, rear_differential=differential,
                                              torque_bias_ratio=bias))


@EXAMPLES
@given(params=traction_params(), force=st.floats(-20_000.0, 20_000.0),
       speed=st.floats(0.0, 60.0), direction=st.sampled_from([-1, 1]))
def test_loads_sum_to_weight(params: TractionParams, force: float, speed: float,
                             direction: int) -> None:
    """The four tire loads sum to W cos(theta) at any operating point."""
    model = VehicleModel.from_params(params)
    loads = wheel_loads(model, force, direction=direction, speed_mps=speed)
    assert_allclose(loads.total_n, model.weight_normal_n, rtol=1e-12)


@EXAMPLES
@given(params=traction_params(layout=Layout.RWD), bias=st.floats(1.0, 10.0),
       mu=st.floats(0.05, 2.0))
def test_open_le_limited_slip_le_locked(params: TractionParams, bias: float,
                                        mu: float) -> None:
    """Open <= limited slip <= locked, and TBR = 1 is the open differential."""
    def limit(differential: Differential, tbr: float = 1.0) -> float:
        model = VehicleModel.from_params(_with_rear_differential(params, differential, tbr))
        return traction_limit(model, friction_coefficient=mu).force_n

    open_force = limit(Differential.OPEN)
    lsd_force = limit(Differential.LIMITED_SLIP, bias)
    locked_force = limit(Differential.LOCKED)
    assert open_force <= lsd_force * (1 + 1e-12)
    assert lsd_force <= locked_force * (1 + 1e-12)
    assert_allclose(limit(Differential.LIMITED_SLIP, 1.0), open_force, rtol=1e-12)


@EXAMPLES
@given(params=traction_params(layout=Layout.AWD), mu=st.floats(0.05, 2.0),
       speed=st.floats(0.0, 50.0))
def test_awd_split_reduces_to_two_wheel_drive(params: TractionParams, mu: float,
                                              speed: float) -> None:
    """AWD with front share 0 is RWD and with front share 1 is FWD, inertia included."""
    for share, layout in ((0.0, Layout.RWD), (1.0, Layout.FWD)):
        awd = replace(params, drivetrain=replace(params.drivetrain, front_torque_fraction=share))
        two = replace(params, drivetrain=replace(params.drivetrain, layout=layout))
        awd_model, two_model = VehicleModel.from_params(awd), VehicleModel.from_params(two)
        assert_allclose(traction_limit(awd_model, friction_coefficient=mu,
                                       speed_mps=speed).force_n,
                        traction_limit(two_model, friction_coefficient=mu,
                                       speed_mps=speed).force_n, rtol=1e-12)
        assert_allclose(awd_model.translating_mass_kg, two_model.translating_mass_kg,
                        rtol=1e-12)
        for gear in range(1, params.drivetrain.gear_count + 1):
            assert_allclose(awd_model.gear(gear).rotating_mass_kg,
                            two_model.gear(gear).rotating_mass_kg, rtol=1e-12)
        assert_allclose(awd_model.front.lateral_shift_per_n,
                        two_model.front.lateral_shift_per_n, rtol=1e-12, atol=1e-15)
        assert_allclose(awd_model.rear.lateral_shift_per_n,
                        two_model.rear.lateral_shift_per_n, rtol=1e-12, atol=1e-15)


@EXAMPLES
@given(params=traction_params(), mu_low=st.floats(0.05, 2.0), mu_high=st.floats(0.05, 2.0),
       direction=st.sampled_from([-1, 1]))
def test_limit_never_falls_as_mu_rises(params: TractionParams, mu_low: float, mu_high: float,
                                       direction: int) -> None:
    """A higher friction coefficient never lowers the limit, nor the cap in any gear."""
    mu_low, mu_high = sorted((mu_low, mu_high))
    model = VehicleModel.from_params(params)
    low = traction_limit(model, friction_coefficient=mu_low, direction=direction)
    high = traction_limit(model, friction_coefficient=mu_high, direction=direction)
    assert abs(high.force_n) >= abs(low.force_n) * (1 - 1e-12)
    gears = range(1, params.drivetrain.gear_count + 1) if direction > 0 else [-1]
    for gear in gears:
        state = model.gear(gear)
        assert torque_cap_nm(model, state, high) >= torque_cap_nm(model, state, low) * (
            1 - 1e-12)


@EXAMPLES
@given(params=traction_params())
def test_cap_scales_inversely_with_overall_ratio_without_inertia(params: TractionParams) -> None:
    """With no rotating inertia, cap x N_tf x eta_tf is the same in every gear."""
    params = replace(params,
                     vehicle=replace(params.vehicle, wheel_inertia_kgm2=0.0),
                     drivetrain=replace(params.drivetrain, engine_inertia_kgm2=0.0,
                                        driveshaft_inertia_kgm2=0.0))
    model = VehicleModel.from_params(params)
    limit = traction_limit(model)
    products = [torque_cap_nm(model, model.gear(g), limit) * model.gear(g).overall_ratio
                * model.gear(g).efficiency for g in range(1, params.drivetrain.gear_count + 1)]
    assert_allclose(products, products[0], rtol=1e-12)
    assert_allclose(products[0], limit.force_n * model.tire_radius_m, rtol=1e-12)


@EXAMPLES
@given(params=traction_params(), mu=st.floats(0.05, 2.0), direction=st.sampled_from([-1, 1]),
       travel=st.sampled_from([-1, 1]), speed=st.floats(0.0, 40.0))
def test_limit_binds_its_constraint(params: TractionParams, mu: float, direction: int,
                                    travel: int, speed: float) -> None:
    """At the limit no wheel is overloaded or lifted, and the named constraint is exact.

    The loads are those published for the same direction of travel (reverse while still
    rolling forward included), so the limit and the loads always agree.
    """
    model = VehicleModel.from_params(params)
    limit = traction_limit(model, friction_coefficient=mu, direction=direction,
                           speed_mps=speed, travel=travel)
    loads = wheel_loads(model, limit.force_n, direction=travel, speed_mps=speed).as_dict()
    assert min(loads.values()) >= -1e-6 * model.weight_normal_n
    for axle in (model.front, model.rear):
        if axle.drive_share == 0.0:
            continue
        axle_force = axle.drive_share * abs(limit.force_n)
        axle_load = loads[f'{axle.name}_left'] + loads[f'{axle.name}_right']
        assert axle_force <= mu * axle_load * (1 + 1e-9) + 1e-9
        light = min(loads[f'{axle.name}_left'], loads[f'{axle.name}_right'])
        if axle.bias_ratio == float('inf'):
            continue
        assert axle_force <= mu * (1 + axle.bias_ratio) * light * (1 + 1e-9) + 1e-9
    if limit.reason is LimitReason.WHEEL_FRICTION:
        axle = model.front if limit.limited_by.startswith('front') else model.rear
        grip = mu * (1 + axle.bias_ratio) * loads[limit.limited_by]
        assert_allclose(axle.drive_share * abs(limit.force_n), grip, rtol=1e-9,
                        atol=1e-9 * model.weight_normal_n)
    elif limit.reason is LimitReason.AXLE_FRICTION:
        axle = model.front if limit.limited_by == 'front' else model.rear
        axle_load = loads[f'{axle.name}_left'] + loads[f'{axle.name}_right']
        assert_allclose(axle.drive_share * abs(limit.force_n), mu * axle_load, rtol=1e-9,
                        atol=1e-9 * model.weight_normal_n)


_FORCES = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 1e308, -1e308, 5e-324, -5e-324, math.inf, -math.inf, math.nan])


def _outcome(call: Callable[[], float]) -> tuple[str, bytes]:
    """What a sum gives: its exception's type, or its value's bits."""
    try:
        return '', struct.pack('<d', call())
    except (OverflowError, ValueError) as err:
        return type(err).__name__, b''


@given(forces=st.tuples(_FORCES, _FORCES, _FORCES, _FORCES),
       driven=st.tuples(st.booleans(), st.booleans(), st.booleans(), st.booleans()))
def test_driven_force_is_the_fsum_of_the_driven_wheels(
        forces: tuple[float, float, float, float],
        driven: tuple[bool, bool, bool, bool]) -> None:
    """driven_force_n is math.fsum of the driven wheels' forces, bit for bit, errors alike."""
    state = ObserverState(stamp_ns=0, wheel_speeds_radps=(0.0, 0.0, 0.0, 0.0),
                          forces_n=forces, primed=True)
    chosen = [force for force, on in zip(forces, driven, strict=True) if on]
    assert _outcome(lambda: state.driven_force_n(driven)) == _outcome(
        lambda: math.fsum(chosen))
