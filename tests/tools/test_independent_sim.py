"""tools/independent_sim.py: reproducible CommonRoad bags and the physics of the committed ones."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from tools.independent_sim import (
    DELAY_NS,
    EPOCH_NS,
    SCENARIOS,
    SCENARIOS_BY_NAME,
    TOPIC_TYPES,
    BagTruth,
    EstimatorVehicle,
    PhysicsCheck,
    check_physics,
    generate,
    read_truth,
)
from tract_estimator.config.params_file import load_params

BAGS = Path(__file__).resolve().parents[2] / 'bags' / 'independent'
NAMES = [scenario.name for scenario in SCENARIOS]
CHANGES = [scenario.name for scenario in SCENARIOS if len(scenario.surfaces) > 1]

RawMessage = tuple[str, int, int, int, bytes]
"""Topic, log time, publish time, sequence and CDR bytes of one MCAP message."""


def _raw_messages(path: Path, *, last_stamp_ns: int | None = None) -> list[RawMessage]:
    """Every message of a bag in file order, up to the wheel-speed log time of a stamp."""
    found = []
    with path.open('rb') as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            if (last_stamp_ns is not None
                    and message.log_time > last_stamp_ns + DELAY_NS['wheel_speeds']):
                continue
            found.append((channel.topic, message.log_time, message.publish_time,
                          message.sequence, bytes(message.data)))
    return found


def _schemas(path: Path) -> dict[str, tuple[str, str, bytes]]:
    """Topic -> (schema name, schema encoding, schema text) from the bag's summary."""
    with path.open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return {channel.topic: (summary.schemas[channel.schema_id].name,
                            summary.schemas[channel.schema_id].encoding,
                            summary.schemas[channel.schema_id].data)
            for channel in summary.channels.values()}


@cache
def _truth(name: str) -> BagTruth:
    return read_truth(BAGS / f'{name}.mcap')


@cache
def _check(name: str) -> PhysicsCheck:
    return check_physics(SCENARIOS_BY_NAME[name], BAGS)


def _summary(name: str) -> dict[str, Any]:
    summary: dict[str, Any] = json.loads(
        (BAGS / f'{name}.truth.json').read_text(encoding='utf-8'))
    return summary


def test_regenerated_first_second_is_the_committed_bag(tmp_path: Path) -> None:
    """The first second of rwd_dry_spin_launch, regenerated: the committed bag's bytes."""
    scenario = SCENARIOS_BY_NAME['rwd_dry_spin_launch']
    bag = generate(scenario, tmp_path, duration_s=1.0)
    committed = BAGS / bag.name
    regenerated = _raw_messages(bag)
    assert len(regenerated) == 101 * 5 + 11
    assert regenerated == _raw_messages(committed, last_stamp_ns=EPOCH_NS + 1_000_000_000)
    assert _schemas(bag) == _schemas(committed)
    assert (tmp_path / f'{scenario.name}.yaml').read_bytes() == (
        BAGS / f'{scenario.name}.yaml').read_bytes()


@pytest.mark.parametrize('name', NAMES)
def test_every_scenario_is_committed_and_small(name: str) -> None:
    """Each scenario has its bag (< 1 MB), parameter file, truth summary and README row."""
    assert (BAGS / f'{name}.mcap').stat().st_size < 1_000_000
    assert (BAGS / f'{name}.yaml').is_file()
    assert _summary(name)['bag'] == f'{name}.mcap'
    assert f'| `{name}` |' in (BAGS / 'README.md').read_text(encoding='utf-8')


@pytest.mark.parametrize('name', NAMES)
def test_topics_types_and_log_times(name: str) -> None:
    """The six topics with their message types; log time = stamp + the topic's fixed delay."""
    schemas = _schemas(BAGS / f'{name}.mcap')
    assert {topic: schema[0] for topic, schema in schemas.items()} == {
        topic: f'tract_estimator_msgs/msg/{short}' for topic, short in TOPIC_TYPES.items()}
    assert {schema[1] for schema in schemas.values()} == {'ros2msg'}
    truth = _truth(name)
    assert truth.times_s[0] == 0.0
    assert truth.times_s[-1] == pytest.approx(SCENARIOS_BY_NAME[name].duration_s)
    gear_times = [time for time, _ in truth.gears]
    assert gear_times[:3] == pytest.approx([0.0, 0.1, 0.2])
    delays = {'/engine_torque': DELAY_NS['engine_torque'], '/gear': DELAY_NS['gear']}
    for topic, log_ns, _, _, _ in _raw_messages(BAGS / f'{name}.mcap')[:20]:
        assert (log_ns - EPOCH_NS) % 10_000_000 == delays.get(topic, DELAY_NS['wheel_speeds'])


@pytest.mark.parametrize('name', NAMES)
def test_parameter_file_describes_the_model(name: str) -> None:
    """The parameter file loads, believes the dry mu and holds the car's derived values."""
    params = load_params(BAGS / f'{name}.yaml')
    scenario = SCENARIOS_BY_NAME[name]
    vehicle = EstimatorVehicle.from_model(scenario.car.model_parameters())
    assert params.vehicle.mass_kg == pytest.approx(vehicle.mass_kg, rel=1e-6)
    assert params.vehicle.cg_to_front_axle_m == pytest.approx(vehicle.cg_to_front_axle_m,
                                                              rel=1e-6)
    assert params.vehicle.cg_height_m == pytest.approx(vehicle.cg_height_m, rel=1e-6)
    assert params.drivetrain.layout.value == vehicle.layout
    assert params.road.friction_coefficient == pytest.approx(vehicle.friction_dry)
    assert _summary(name)['prior_friction_coefficient'] == pytest.approx(vehicle.friction_dry)


@pytest.mark.parametrize('name', NAMES)
def test_static_loads_and_their_sum(name: str) -> None:
    """Static loads are W c / 2L and W b / 2L to 0.5 %; the four loads sum to m g within 1.5 %."""
    check = _check(name)
    assert check.static_error_pct < 0.5
    assert check.weight_error_pct < 1.5


@pytest.mark.parametrize('name', NAMES)
def test_settled_load_transfer_is_gillespies(name: str) -> None:
    """Once the body has stopped pitching, the gripping driven axle carries the book's load."""
    settled = _check(name).settled_error_pct
    assert settled is not None
    rms_pct, max_pct = settled
    assert rms_pct < 1.0
    assert max_pct < 3.0


@pytest.mark.parametrize('name', NAMES)
def test_driven_tires_saturate_at_the_magic_formula_peak(name: str) -> None:
    """F_x reaches but never exceeds mu F_z; a spinning tire passes 0.5-0.9 of it."""
    check = _check(name)
    assert 0.97 < check.peak_utilisation <= 1.0 + 1e-6
    if name == 'rwd_dry_grip_launch':
        assert check.spin_utilisation is None
        assert _summary(name)['past_peak_intervals_s'] == []
        return
    assert check.spin_utilisation is not None
    low, high = check.spin_utilisation
    assert 0.5 < low < high < 0.9


@pytest.mark.parametrize('name', CHANGES)
def test_friction_step_is_in_the_truth(name: str) -> None:
    """The true mu steps at the documented time; onto low friction the wheels pass the peak."""
    truth = _truth(name)
    (change,) = _summary(name)['surface_changes']
    before = [mu for time, mu in zip(truth.times_s, truth.friction_coefficient, strict=True)
              if time < change['time_s']]
    after = [mu for time, mu in zip(truth.times_s, truth.friction_coefficient, strict=True)
             if time >= change['time_s']]
    assert before == pytest.approx([change['mu_before']] * len(before))
    assert after == pytest.approx([change['mu_after']] * len(after))
    if change['mu_after'] < change['mu_before']:
        assert change['first_past_peak_s'] - change['time_s'] < 0.1
        index = truth.times_s.index(change['time_s'])
        limit_before, limit_after = truth.traction_limit_n[index - 1:index + 1]
        assert limit_after / limit_before == pytest.approx(
            change['mu_after'] / change['mu_before'], rel=0.01)
