"""The replay's running summary equals the one computed from the full log, bit for bit."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.config.params_file import load_params
from tract_estimator.messages.cdr import encode_engine_torque, encode_gear_state, encode_wheel_quad
from tract_estimator.messages.topics import INPUT_TOPICS
from tract_estimator.replay import ReplayLog, replay_offline
from tract_estimator.replay.golden import read_expectation
from tract_estimator.sim.scenarios import SCENARIOS


@pytest.mark.parametrize('name', [scenario.name for scenario in SCENARIOS])
def test_running_summary_equals_the_log_summary(repo_root: Path, tmp_path: Path,
                                                name: str) -> None:
    """Every committed bag: the summary without a log is the summary with one."""
    expected = read_expectation(repo_root / 'bags' / f'{name}.expected.json')
    params = load_params(repo_root / expected['params'])
    bag = repo_root / 'bags' / f'{name}.mcap'
    logged = replay_offline(bag, params, tmp_path / 'a.mcap', log=ReplayLog())
    running = replay_offline(bag, params, tmp_path / 'b.mcap')
    assert running.as_dict() | {'output': ''} == logged.as_dict() | {'output': ''}
    assert (tmp_path / 'a.mcap').read_bytes() == (tmp_path / 'b.mcap').read_bytes()


def _odd_bag(path: Path) -> Path:
    """Stale and rejected inputs, jittered stamps, a zero stamp, a long gap, cap active."""
    with BagWriter(path) as writer:
        ids = {name: writer.add_topic(f'/{name}', type_name, qos=OfferedQos.SENSOR_DATA)
               for name, type_name in INPUT_TOPICS.items()}
        start = 1_000_000_000_000
        for index in range(400):
            stamp = start + index * 10_000_000 + (index * 7919) % 3_000_000
            if index >= 350:  # a 3 s silence: a stamp gap beyond 32-bit nanoseconds
                stamp += 3_000_000_000
            if index > 20 and not 150 < index < 220:  # torque missing for a while: STALE
                torque = math.nan if index % 37 == 0 else 900.0 * (index % 3)
                writer.write(ids['engine_torque'], stamp, encode_engine_torque(stamp, 'b',
                                                                               torque))
            writer.write(ids['gear'], stamp + 1, encode_gear_state(stamp, 'b',
                                                                   9 if index % 53 == 0 else 1))
            speed = 5.0 + 0.1 * index
            writer.write(ids['wheel_speeds'], stamp + 2, encode_wheel_quad(
                0 if index == 300 else stamp, 'b', (speed, speed, speed * 1.5, speed * 1.2)))
    return path


def test_running_summary_equals_the_log_summary_on_odd_inputs(repo_root: Path,
                                                              tmp_path: Path) -> None:
    """STALE and INVALID outputs, negative margins and an active cap: still the same numbers."""
    params = load_params(repo_root / 'config' / 'gillespie_rwd.yaml')
    bag = _odd_bag(tmp_path / 'odd.mcap')
    logged = replay_offline(bag, params, tmp_path / 'a.mcap', log=ReplayLog())
    running = replay_offline(bag, params, tmp_path / 'b.mcap')
    assert logged.status_counts['stale'] and logged.status_counts['invalid']
    assert logged.time_over_limit_s > 0.0 and logged.cap_active_s > 0.0
    assert running.as_dict() | {'output': ''} == logged.as_dict() | {'output': ''}
