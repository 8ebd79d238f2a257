"""Simulator sanity: grip below the limit, wheelspin above it, differentials, determinism."""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Iterator
from pathlib import Path

import pytest

from tract_estimator.config.params_file import load_params
from tract_estimator.core.limits import traction_limit
from tract_estimator.core.loads import wheel_loads
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import Differential, TractionParams
from tract_estimator.sim import (
    SCENARIOS,
    FrictionProfile,
    GearSchedule,
    LoadSensitiveTire,
    LongitudinalSimulator,
    MagicFormula,
    Scenario,
    SimSample,
    TorqueProfile,
    record_scenario,
)

REPO = Path(__file__).resolve().parents[2]


def _run(params_file: str, torque_nm: float, mu: float, *, seconds: float = 4.0,
         gear: int = 1) -> list[SimSample]:
    scenario = Scenario(name='test', description='', params=params_file, duration_s=seconds,
                        torque=TorqueProfile(((0.0, 0.0), (0.5, torque_nm))),
                        gears=GearSchedule(((0.0, gear),)),
                        friction=FrictionProfile(((0.0, mu),)))
    params = load_params(REPO / params_file)
    return list(LongitudinalSimulator(params, scenario).run())


def test_magic_formula_peaks_at_one() -> None:
    """The normalised force peaks at 1 (F = mu F_z) and its slope at 0 is B C."""
    tire = MagicFormula()
    peak = max(tire.force_ratio(index / 1000.0) for index in range(1, 1000))
    assert peak == pytest.approx(1.0, abs=1e-4)
    assert tire.slope(0.0) == pytest.approx(tire.stiffness_b * tire.shape_c)
    assert tire.force_ratio(-0.1) == pytest.approx(-tire.force_ratio(0.1))


def test_below_the_limit_slip_is_small_and_loads_match_the_core() -> None:
    """At constant torque below the limit: slip a few percent, loads those of core.loads."""
    params = load_params(REPO / 'config' / 'gillespie_rwd.yaml')
    samples = _run('config/gillespie_rwd.yaml', 120.0, 0.62)
    final = samples[-1]
    assert max(abs(slip) for slip in final.slip_ratio) < 0.06
    assert final.drive_force_n < final.traction_limit_n
    expected = wheel_loads(VehicleModel.from_params(params), final.drive_force_n,
                           speed_mps=final.speed_mps).as_tuple()
    assert final.loads_n == pytest.approx(expected, rel=2e-3)
    assert sum(final.loads_n) == pytest.approx(params.vehicle.weight_n, rel=1e-9)
    # Steady state: the body's acceleration is the ground force net of road load over M.
    assert final.accel_mps2 == pytest.approx(final.drive_force_n / params.vehicle.mass_kg,
                                             rel=0.02)


def test_loads_at_rest_are_static_with_rolling_resistance() -> None:
    """At rest the body feels no rolling resistance, so neither do the loads (no transfer)."""
    params = load_params(REPO / 'config' / 'modern_pickup.yaml')
    assert params.road.rolling_resistance_coefficient > 0.0
    first = _run('config/modern_pickup.yaml', 0.0, 0.85, seconds=0.05)[-1]
    assert first.speed_mps == 0.0
    vehicle = params.vehicle
    static_front = vehicle.weight_n * vehicle.cg_to_rear_axle_m / vehicle.wheelbase_m
    # The unfaded core value would put ~61 N more on the front axle of this truck.
    assert first.loads_n[0] + first.loads_n[1] == pytest.approx(static_front, abs=1e-6)


def test_above_the_limit_the_driven_wheels_spin() -> None:
    """Above the limit the driven wheels' slip grows and the ground force saturates."""
    samples = _run('bags/gillespie_rwd_wet_locked.yaml', 300.0, 0.5)
    late = samples[-1]
    assert min(late.slip_ratio[2:]) > 0.5
    assert max(abs(slip) for slip in late.slip_ratio[:2]) < 0.01
    rear_grip = 0.5 * (late.loads_n[2] + late.loads_n[3])
    assert late.drive_force_n <= rear_grip * 1.0001
    assert late.drive_force_n > 0.5 * rear_grip


def test_open_differential_spins_the_light_wheel_only() -> None:
    """With an open diff the lightly loaded right rear spins, the left rear keeps gripping."""
    late = _run('bags/gillespie_rwd_wet.yaml', 300.0, 0.5, seconds=2.0)[-1]
    assert late.loads_n[3] < late.loads_n[2]
    assert late.slip_ratio[3] > 1.0
    assert late.slip_ratio[2] < 0.1


def test_locked_differential_turns_both_wheels_together() -> None:
    """A locked diff keeps both rear wheels at one speed, spinning or not."""
    for sample in _run('bags/gillespie_rwd_wet_locked.yaml', 300.0, 0.5, seconds=2.0):
        assert sample.wheel_speeds_radps[2] == pytest.approx(sample.wheel_speeds_radps[3])


def test_limited_slip_stays_within_its_bias() -> None:
    """The AWD car's rear LSD (TBR 2.5) holds its wheels together below the bias."""
    for sample in _run('config/modern_awd.yaml', 300.0, 0.9, seconds=2.0):
        assert sample.wheel_speeds_radps[2] == pytest.approx(sample.wheel_speeds_radps[3])


def test_friction_step_hits_the_front_axle_first() -> None:
    """Driving onto ice, the driven rear wheels spin once the rear axle reaches it."""
    scenario = next(item for item in SCENARIOS if item.name == 'mu_step_dry_to_ice')
    params = load_params(REPO / scenario.params)
    samples = list(LongitudinalSimulator(params, scenario).run())
    wheelbase = params.vehicle.wheelbase_m
    before = [s for s in samples if s.distance_m < 25.0]
    after = [s for s in samples if s.distance_m > 25.0 + wheelbase + 5.0]
    assert before and after
    assert max(s.slip_ratio[2] for s in before) < 0.1
    assert max(s.slip_ratio[2] for s in after) > 0.5
    assert after[-1].friction_coefficient == 0.1


@pytest.mark.parametrize('scenario', SCENARIOS, ids=[item.name for item in SCENARIOS])
def test_committed_bags_regenerate_byte_for_byte(scenario: Scenario, tmp_path: Path) -> None:
    """`tract sim` reproduces every committed bag exactly (what `make bags` relies on)."""
    out = tmp_path / f'{scenario.name}.mcap'
    record_scenario(scenario, out, root=REPO)
    committed = REPO / 'bags' / f'{scenario.name}.mcap'
    assert hashlib.sha256(out.read_bytes()).digest() == hashlib.sha256(
        committed.read_bytes()).digest()
    assert committed.stat().st_size < 2_000_000


_LSD_MU = 0.6
"""Road friction of the limited-slip tests."""


def _lsd_car(differential: str, bias_ratio: float = 1.0) -> TractionParams:
    """Gillespie's RWD car on a narrow rear track with a short gear: a big transverse shift.

    Track 1.0 m, N_f 1.5 and one 8.0 gear put much of the pinion torque into the rear wheel
    loads, so open, limited-slip and locked limits lie far apart; wheel inertia 1 kg m^2.
    """
    params = load_params(REPO / 'config' / 'gillespie_rwd.yaml')
    vehicle = dataclasses.replace(params.vehicle, track_rear_m=1.0, wheel_inertia_kgm2=1.0)
    drivetrain = dataclasses.replace(
        params.drivetrain, final_drive_ratio=1.5, gear_ratios=(8.0,), gear_efficiencies=(0.95,),
        rear_differential=Differential(differential), torque_bias_ratio=bias_ratio)
    road = dataclasses.replace(params.road, friction_coefficient=_LSD_MU)
    return dataclasses.replace(params, vehicle=vehicle, drivetrain=drivetrain, road=road)


def _drive(params: TractionParams, torque: TorqueProfile, seconds: float,
           ) -> Iterator[LongitudinalSimulator]:
    """Step the simulator through ``torque`` in first gear, yielding it after every step."""
    scenario = Scenario(name='test', description='', params='', duration_s=seconds,
                        torque=torque, gears=GearSchedule(((0.0, 1),)),
                        friction=FrictionProfile(((0.0, _LSD_MU),)))
    simulator = LongitudinalSimulator(params, scenario)
    for _ in range(round(seconds / simulator.settings.step_s)):
        simulator.step(torque.torque_nm(simulator.time_s), 1)
        yield simulator


def _peak_ground_force(params: TractionParams) -> float:
    """Largest ground force on a slow torque ramp through the limit (quasi-steady)."""
    ramp = TorqueProfile(((0.0, 0.0), (3.0, 300.0)))
    return max(sim.sample(0.0, 1).drive_force_n for sim in _drive(params, ramp, 3.0))


def test_limited_slip_saturates_at_the_core_limit() -> None:
    """The ground force at saturation lies between open and locked and is the core's limit.

    The peak of a slow ramp exceeds the quasi-static limit slightly: the light wheel is
    accelerating with the car (and spinning up as it breaks away), and a differential passes
    that inertia torque to the heavy wheel too, TBR times over; measured +0.5 % (open) to
    +0.9 % (TBR 1.5). 2 % allows for that and still fails the old errors: a doubled friction
    torque makes TBR 1.2 act like 1.44 (+10 %), re-locking at once gave the locked limit (+14 %).
    """
    model_limit = {}
    peaks = {}
    for name, differential, bias in (('open', 'open', 1.0), ('1.2', 'limited_slip', 1.2),
                                     ('1.5', 'limited_slip', 1.5),
                                     ('2.0', 'limited_slip', 2.0), ('locked', 'locked', 1.0)):
        params = _lsd_car(differential, bias)
        model_limit[name] = traction_limit(VehicleModel.from_params(params)).force_n
        peaks[name] = _peak_ground_force(params)
    assert peaks['open'] < peaks['1.2'] < peaks['1.5'] <= peaks['2.0'] <= peaks['locked']
    for name in ('1.2', '1.5', '2.0'):
        assert peaks[name] == pytest.approx(model_limit[name], rel=0.02), name
    # TBR 2.0 already reaches the axle's total friction: the locked limit binds.
    assert model_limit['2.0'] == pytest.approx(model_limit['locked'])


def test_slipping_limited_slip_biases_torque_by_its_ratio() -> None:
    """While the LSD slips, the slow (heavy) wheel gets TBR times the fast wheel's torque."""
    bias = 1.5
    ratios = []
    for sim in _drive(_lsd_car('limited_slip', bias),
                      TorqueProfile(((0.0, 0.0), (0.5, 400.0))), 1.0):
        left, right = sim.omega[2], sim.omega[3]
        if not sim._axles[1].stuck and abs(left - right) > 1.0:
            slow, fast = (2, 3) if left < right else (3, 2)
            ratios.append(sim.wheel_torques_nm[slow] / sim.wheel_torques_nm[fast])
    assert len(ratios) > 300
    # The friction torque follows the axle torque one step late: ratios within 0.5 %.
    assert min(ratios) == pytest.approx(bias, rel=5e-3)
    assert max(ratios) == pytest.approx(bias, rel=5e-3)


def test_limited_slip_wheels_separate_then_relock() -> None:
    """Past its bias the LSD lets the light wheel spin up; with the torque cut it re-locks."""
    torque = TorqueProfile(((0.0, 0.0), (0.5, 400.0), (1.0, 400.0), (1.5, 50.0)))
    history = [(sim.time_s, sim.omega[2], sim.omega[3], sim._axles[1].stuck)
               for sim in _drive(_lsd_car('limited_slip', 1.5), torque, 4.0)]
    spinning = [right - left for time_s, left, right, _ in history if 0.6 < time_s < 1.5]
    assert min(spinning) > 10.0  # the lightly loaded right rear runs ahead
    relocked = [time_s for time_s, _, _, stuck in history if time_s > 1.5 and stuck]
    assert relocked
    after = [(left, right) for time_s, left, right, _ in history if time_s >= relocked[0]]
    assert all(left == pytest.approx(right, abs=1e-9) for left, right in after)
    assert all(stuck for time_s, _, _, stuck in history if time_s >= relocked[0])


def test_load_sensitive_tire_peaks_at_mu_fz_at_its_nominal_load() -> None:
    """Burckhardt shape normalised to a peak of mu F_z at F_z0; lighter wheels grip more."""
    tire = LoadSensitiveTire(nominal_load_n=4000.0)
    slips = [index / 1000.0 for index in range(1, 1000)]
    peak = max(tire.force_n(0.5, 4000.0, slip) for slip in slips)
    assert peak == pytest.approx(0.5 * 4000.0, rel=1e-4)
    light = max(tire.force_n(0.5, 2000.0, slip) for slip in slips) / 2000.0
    heavy = max(tire.force_n(0.5, 6000.0, slip) for slip in slips) / 6000.0
    assert light > 0.5 > heavy
    assert tire.force_n(0.5, 4000.0, 1.0) / peak < 0.7  # spinning: far below the peak
    assert tire.force_n(0.5, 4000.0, -0.1) == -tire.force_n(0.5, 4000.0, 0.1)
    step = 1e-6
    numeric = (tire.force_n(0.5, 4000.0, 0.05 + step) - tire.force_n(0.5, 4000.0, 0.05)) / step
    assert tire.slope_n(0.5, 4000.0, 0.05) == pytest.approx(numeric, rel=1e-3)
