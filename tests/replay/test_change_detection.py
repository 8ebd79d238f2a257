"""Change detection: each committed bag still replays to the summary numbers stored beside it.

``bags/<name>.expected.json`` are written by this code (``tract sim --all --out-dir bags
--update-expected``), so agreeing with them shows that nothing changed, not that anything is
right. What the numbers should be is checked against independent references elsewhere: the
book's worked examples (``tests/core/test_reference.py``), bags of an independent multi-body
simulator with its own truth (``bags/independent``, ``tests/tools``), the simulator's truth in
these bags (``tests/replay/test_scenario_bags.py``), and rclpy's and rosbags' own decoders.
After an intended change of the physics or the simulator, regenerate the files and say why in
the commit.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tract_estimator.config.params_file import load_params
from tract_estimator.replay import replay_offline
from tract_estimator.replay.golden import differences, read_expectation
from tract_estimator.sim.scenarios import SCENARIOS

NAMES = [scenario.name for scenario in SCENARIOS]


@pytest.mark.parametrize('name', NAMES)
def test_bag_still_replays_to_its_stored_summary(repo_root: Path, tmp_path: Path,
                                                name: str) -> None:
    """Each committed bag replays to its stored summary numbers, within their tolerances."""
    expected = read_expectation(repo_root / 'bags' / f'{name}.expected.json')
    summary = replay_offline(repo_root / 'bags' / f'{name}.mcap',
                             load_params(repo_root / expected['params']), tmp_path / 'out.mcap')
    assert differences(expected, summary) == []
    assert summary.status_counts['ok'] == summary.outputs
    assert summary.truth_compared == summary.outputs
