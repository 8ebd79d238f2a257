"""Closed-loop behaviour of the built-in controllers on the prototype scenarios (in process)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.params_file import load_params
from tract_estimator.core.friction import FrictionMode
from tract_estimator.core.limits import traction_limit
from tract_estimator.core.model import VehicleModel
from tract_estimator.prototype import (
    PROTOTYPE_SCENARIOS,
    ideal_launch,
    prototype_scenario,
    write_run_bag,
)
from tract_estimator.prototype.scenarios import PrototypeScenario
from tract_estimator.replay import replay_offline
from tract_estimator.sim.scenarios import FrictionProfile, GearSchedule, Scenario, TorqueProfile

from .runs import REPO_ROOT, configuration, metrics, scenario_run, slips_after

SETTLED_AFTER_S = 1.5
"""Slip is judged from here on: 1.3 s after the driver floors it, past the launch transient."""
SLIP_BAND = 0.01
"""cap+slip keeps the driven-wheel slip within target + this once settled."""
MEAN_SLIP_TOLERANCE = 0.005
"""cap+slip's mean slip over the whole launch lies within this of the target."""
SHORT_S = 3.0
"""Runs that only need the launch transient stop here."""


@pytest.mark.parametrize('name', ['rwd_wet', 'rwd_ice', 'fwd_ice'])
def test_cap_lowers_peak_slip_against_none(name: str) -> None:
    """On wet and ice the cap keeps the peak driven-wheel slip far below an uncontrolled launch."""
    uncontrolled = metrics(name, 'none', SHORT_S)
    capped = metrics(name, 'cap', SHORT_S)
    assert uncontrolled.peak_slip > 1.0  # the wheels spin up
    assert capped.peak_slip < 0.2  # near the tire's force peak (0.18), no further
    assert capped.peak_slip < 0.2 * uncontrolled.peak_slip


@pytest.mark.parametrize('name', ['rwd_wet', 'rwd_ice', 'rwd_ice_optimistic', 'fwd_ice'])
def test_cap_slip_holds_the_target_slip(name: str) -> None:
    """cap+slip holds the slip at its target once settled, also with mu set 50 % too high."""
    run = scenario_run(name, 'cap+slip')
    target = configuration(run.scenario).controller.target_slip
    settled = slips_after(run, SETTLED_AFTER_S)
    assert max(settled) <= target + SLIP_BAND
    assert min(settled) >= target - SLIP_BAND
    assert abs(metrics(name, 'cap+slip').mean_slip - target) <= MEAN_SLIP_TOLERANCE
    assert metrics(name, 'cap+slip').time_to_target_s is not None


def test_cap_alone_spins_when_a_fixed_mu_is_overestimated() -> None:
    """With mu fixed at 0.15 on a 0.1 road the cap lets the wheels spin; the slip trim does not."""
    fixed = FrictionMode.FIXED
    assert metrics('rwd_ice_optimistic', 'cap', SHORT_S, fixed).peak_slip > 1.0
    assert metrics('rwd_ice_optimistic', 'cap+slip', SHORT_S, fixed).peak_slip < 0.25


def test_online_friction_keeps_the_cap_alone_off_the_spin() -> None:
    """Believed 0.15, true 0.1: the online estimate finds the road and the cap alone holds it."""
    online = metrics('rwd_ice_optimistic', 'cap')
    assert online.peak_slip < 0.3
    assert online.mean_slip < 0.15
    assert online.time_to_target_s is not None


@pytest.mark.parametrize('name', ['rwd_dry', 'rwd_wet', 'rwd_ice', 'rwd_ice_optimistic',
                                  'fwd_ice'])
def test_online_friction_costs_cap_slip_nothing(name: str) -> None:
    """cap+slip with the online estimate is no worse than with the fixed mu, on every scenario."""
    online, fixed = metrics(name, 'cap+slip'), metrics(name, 'cap+slip',
                                                         friction=FrictionMode.FIXED)
    assert online.peak_slip <= fixed.peak_slip + 0.01
    assert online.mean_slip <= fixed.mean_slip + 0.01
    assert online.time_to_target_s is not None and fixed.time_to_target_s is not None
    assert online.time_to_target_s <= 1.01 * fixed.time_to_target_s


def test_cap_costs_under_one_percent_on_dry() -> None:
    """On a dry road with ample traction the cap costs less than 1 % in time to 100 km/h."""
    free, capped = metrics('rwd_dry', 'none'), metrics('rwd_dry', 'cap')
    assert free.time_to_target_s is not None and capped.time_to_target_s is not None
    assert free.demand_over_limit_s == 0.0  # the driver stays below the limit: ample traction
    assert capped.time_to_target_s <= 1.01 * free.time_to_target_s


@pytest.mark.parametrize('name', ['rwd_wet', 'rwd_ice', 'fwd_ice'])
def test_cap_with_true_mu_is_within_five_percent_of_ideal(name: str) -> None:
    """With the true mu the cap reaches the target speed within 5 % of the limit-held ideal."""
    scenario = prototype_scenario(name)
    ideal = ideal_launch(scenario, configuration(scenario).params)
    capped = metrics(name, 'cap')
    assert capped.time_to_target_s is not None
    assert ideal.time_to_target_s <= capped.time_to_target_s <= 1.05 * ideal.time_to_target_s


def test_ideal_launch_matches_constant_acceleration(tmp_path: Path) -> None:
    """Without drag or rolling resistance the ideal is a constant-acceleration launch."""
    text = (REPO_ROOT / 'examples/prototype/rwd_wet.yaml').read_text(encoding='utf-8')
    text = text.replace('    road:\n', '    road:\n      rolling_resistance_coefficient: 0.0\n'
                        '      air_density_kgpm3: 0.0\n')
    path = tmp_path / 'no_road_load.yaml'
    path.write_text(text, encoding='utf-8')
    params = load_params(path)
    model = VehicleModel.from_params(params)
    limit = traction_limit(model, friction_coefficient=0.5, direction=1).force_n
    scenario = PrototypeScenario(Scenario(
        name='flat', description='', params=str(path), duration_s=20.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (0.6, 100.0))),
        gears=GearSchedule(((0.0, 1),)), friction=FrictionProfile(((0.0, 0.5),))),
        target_speed_mps=10.0)
    ideal = ideal_launch(scenario, params)
    accel = limit / model.translating_mass_kg
    assert ideal.start_s == 0.5
    assert math.isclose(ideal.time_to_target_s, 0.5 + 10.0 / accel, rel_tol=1e-6)
    assert math.isclose(ideal.distance_to_target_m, 50.0 / accel, rel_tol=1e-6)


def test_runs_are_deterministic() -> None:
    """Two runs of the same scenario and controller are identical, instant by instant."""
    first = scenario_run('rwd_ice_optimistic', 'cap+slip', SHORT_S)
    scenario_run.cache_clear()
    second = scenario_run('rwd_ice_optimistic', 'cap+slip', SHORT_S)
    assert first.samples == second.samples


def test_run_ends_at_the_target_speed() -> None:
    """A run stops at the first instant at or above the target speed, with the crossing time."""
    run = scenario_run('rwd_wet', 'cap')
    target = run.scenario.target_speed_mps
    assert run.samples[-1].sim.speed_mps >= target > run.samples[-2].sim.speed_mps
    time_to_target = metrics('rwd_wet', 'cap').time_to_target_s
    assert time_to_target is not None
    assert run.samples[-2].time_s < time_to_target <= run.samples[-1].time_s


def test_commands_respect_the_published_cap() -> None:
    """The cap controller never exceeds the cap or the driver; cap+slip never exceeds the cap."""
    for controller in ('cap', 'cap+slip'):
        for sample in scenario_run('rwd_wet', controller).samples:
            assert sample.command_nm <= min(sample.driver_torque_nm, sample.state.torque_cap_nm)
            assert sample.command_nm >= 0.0


def test_bag_holds_the_run_and_replays_to_the_same_outputs(tmp_path: Path) -> None:
    """The bag has inputs, outputs, truth and the command; tract replay recomputes the outputs."""
    run = scenario_run('rwd_ice_optimistic', 'cap+slip', SHORT_S)
    bag = write_run_bag(run, tmp_path / 'run.mcap')
    with BagReader(bag) as reader:
        topics = {channel.topic: channel.type_name for channel in reader.channels}
        commands = [reader.decode(message).torque_nm for message in
                    reader.messages(['/controller/torque_command'])]
        recorded = [message.data for message in reader.messages(['/traction_state'])]
    assert topics['/controller/torque_command'] == 'tract_estimator_msgs/msg/EngineTorque'
    for topic in ('/engine_torque', '/gear', '/wheel_speeds', '/wheel_loads', '/torque_cap',
                  '/truth/traction_state', '/controller/driver_torque'):
        assert topic in topics
    assert commands == [sample.command_nm for sample in run.samples]
    replayed_path = tmp_path / 'replayed.mcap'
    replay_offline(bag, run.params, replayed_path)
    with BagReader(replayed_path) as reader:
        replayed = [message.data for message in reader.messages(['/traction_state'])]
    assert replayed == recorded


def test_every_scenario_names_a_valid_parameter_file() -> None:
    """Each scenario's parameter file loads, with its controller group, and drives its layout."""
    for scenario in PROTOTYPE_SCENARIOS:
        config = configuration(scenario)
        assert config.controller.target_slip == 0.1
        true_mu = scenario.scenario.friction.segments[0][1]
        believed = config.params.road.friction_coefficient
        expected = 1.5 * true_mu if scenario.name.endswith('optimistic') else true_mu
        assert math.isclose(believed, expected)
