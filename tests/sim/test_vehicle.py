"""Simulator sanity: grip below the limit, wheelspin above it, differentials, determinism."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from tract_estimator.core.loads import wheel_loads
from tract_estimator.core.model import VehicleModel
from tract_estimator.io.params_file import load_params
from tract_estimator.sim import (
    SCENARIOS,
    FrictionProfile,
    GearSchedule,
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
