"""The committed scenario bags: the estimate against the simulator's truth, and decoding.

The truth here is the simulator's (``tract_estimator.sim``, which shares the core's model of the
car but has its own tires and integration); the stored summaries are compared in
``test_change_detection.py``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from tract_estimator.config.params_file import load_params
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.replay import ReplaySummary, replay_offline
from tract_estimator.replay.golden import read_expectation
from tract_estimator.sim.scenarios import SCENARIOS

NAMES = [scenario.name for scenario in SCENARIOS]

LOAD_RMS_TOLERANCE_PCT = {
    # Below the limit the estimator's eq 2-9 force is the truth's: only transients differ.
    'rwd_dry_launch': 1.0,
    'shifts_all_gears': 1.0,
    # Wheelspin: past the peak the loads follow the observed tire force (the truth's, with
    # the observer's 20 ms lag), so only the moments around the spin's start differ.
    'rwd_wet_open': 1.0,
    'rwd_wet_locked': 1.0,
    'rwd_wet_burckhardt': 1.0,
    'fwd_ice_launch': 1.0,
    'mu_step_dry_to_ice': 1.0,
    # The torque cut before the first shift: first-gear driveline inertia keeps pushing while
    # the slip relaxes, a transient the quasi-static model does not have.
    'awd_launch': 2.5,
}
"""Largest RMS load error per wheel [% of mean true load], as bags/README.md states."""


def _replay(repo_root: Path, name: str, out: Path) -> ReplaySummary:
    expected = read_expectation(repo_root / 'bags' / f'{name}.expected.json')
    return replay_offline(repo_root / 'bags' / f'{name}.mcap',
                          load_params(repo_root / expected['params']), out)


@pytest.mark.parametrize('name', NAMES)
def test_loads_track_truth(repo_root: Path, tmp_path: Path, name: str) -> None:
    """Estimated loads stay within the scenario's stated RMS error of the true loads."""
    summary = _replay(repo_root, name, tmp_path / 'out.mcap')
    assert len(summary.load_errors) == 4
    for error in summary.load_errors:
        assert error.rms_pct < LOAD_RMS_TOLERANCE_PCT[name], error


def test_tolerance_table_covers_every_scenario() -> None:
    """Every scenario has a stated load tolerance."""
    assert set(LOAD_RMS_TOLERANCE_PCT) == set(NAMES)


@pytest.mark.parametrize('name', ['rwd_dry_launch', 'awd_launch'])
def test_output_decodes_with_mcap_and_rosbags(repo_root: Path, tmp_path: Path, name: str) -> None:
    """Every message of an output bag decodes with mcap_ros2 and with rosbags."""
    out = tmp_path / 'out.mcap'
    summary = _replay(repo_root, name, out)
    with out.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        bag_summary = reader.get_summary()
        assert bag_summary is not None
        stats = bag_summary.statistics
        topics = {channel.topic for channel in bag_summary.channels.values()}
        decoded = sum(1 for _ in reader.iter_decoded_messages())
    assert header.profile == 'ros2'
    assert stats is not None and stats.message_count == decoded
    assert {'/wheel_loads', '/traction_state', '/torque_cap', '/wheel_speeds',
            '/truth/wheel_loads'} <= topics
    assert decoded == summary.copied_messages + len(OUTPUTS) * summary.outputs
    with AnyReader([out]) as bag:
        count = 0
        for connection, _, raw in bag.messages():
            message = bag.deserialize(raw, connection.msgtype)
            count += 1
        assert count == decoded
        state = next(c for c in bag.connections if c.topic == '/traction_state')
        assert state.msgtype == 'tract_estimator_msgs/msg/TractionState'
    assert message is not None
