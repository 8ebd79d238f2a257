"""Offline replay reads the estimator.* parameters from the parameter file, as the node does."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_offline_replay_uses_the_files_estimator_settings(
        tract: Callable[..., subprocess.CompletedProcess[str]], tmp_path: Path) -> None:
    """Offline replay applies estimator.* from --params: a 10 ms gear timeout makes most STALE."""
    params = tmp_path / 'rwd.yaml'
    params.write_text((REPO / 'config' / 'gillespie_rwd.yaml').read_text(encoding='utf-8')
                      .rstrip('\n') + '\n    estimator:\n      gear_timeout_s: 0.01\n'
                      '      fallback_torque_cap_nm: 7.0\n', encoding='utf-8')
    result = tract('replay', REPO / 'bags' / 'rwd_dry_launch.mcap', '--params', params,
                   '--out', tmp_path / 'out.mcap', '--json')
    assert result.returncode == 0, result.stderr
    counts = json.loads(result.stdout)['status_counts']
    # Gear comes at 10 Hz, so eight of every ten wheel-speed samples find it older than 10 ms.
    assert counts['stale'] == 800
    assert counts['ok'] == 201
