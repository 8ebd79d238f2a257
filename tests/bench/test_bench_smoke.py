"""Every benchmark runs in its tiny configuration and prints its rows (no timing asserted)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from bench.table import COLUMNS, Row, format_table

EXPECTED_ROWS = (
    'core: evaluate, one scalar update [us]',
    'core: Estimator per wheel-speed sample (rwd_wet_open, friction online) [us]',
    'core: the same on the Python source [us]',
    'replay: shifts_all_gears.mcap (sim, truth) [msg/s]',
    'replay: shifts_all_gears.mcap (sim, truth), real-time factor',
    'replay: shifts_all_gears.mcap (sim, truth), no output bag (fleet), real-time factor',
    'replay: shifts_all_gears.mcap (sim, truth), Python source [s]',
    'replay: synthetic',
    'replay: synthetic',
    'replay: synthetic',
    'replay: synthetic',
    'memory: peak RSS',
    'fleet: 1 worker',
    'fleet: 2 workers',
    'fleet: 2 workers, mean task time [s]',
    'fleet: client peak RSS',
    'fleet: worker peak RSS',
    'node: latency 100 Hz p50 [us]',
    'node: latency 100 Hz p99 [us]',
    'node: latency 100 Hz max [us]',
    'node: latency 1 kHz p50 [us]',
    'node: latency 1 kHz p99 [us]',
    'node: latency 1 kHz max [us]',
    'node: CPU at 100 Hz [% of one core]',
    'node: CPU at 1 kHz [% of one core]',
    'node: drops at 100 Hz',
    'node: drops at 1 kHz',
    "node: latency 1 kHz p50, against the lean relay [us]",
    "node: latency 1 kHz p99, against the lean relay [us]",
    "node: CPU at 1 kHz, against the lean relay",
    'profile 1 kHz: executor',
    'profile 1 kHz: rclpy take',
    "profile 1 kHz: node: the callbacks' own work",
    'profile 1 kHz: node: publish',
    'profile 1 kHz: spin thread CPU, total [',
    'profile 1 kHz: middleware threads',
    "profile 1 kHz: spin thread CPU, total, against the lean relay",
)

DETAIL_ROWS = (
    'profile 1 kHz: node: convert in',
    'profile 1 kHz: node: Estimator.on_wheel_speeds',
    'profile 1 kHz: node: Estimator.on_engine_torque',
    'profile 1 kHz: node: convert out',
    'profile 1 kHz: node: rest',
    'profile 1 kHz: Estimator.on_wheel_speeds in the node [us per call]',
)
"""Profile rows of a node that calls the estimator and the codecs from Python (the source
build): the compiled path calls them from C, where the profile's wrappers do not see them."""


def test_quick_run_prints_one_table(tmp_path: Path, ros_env: dict[str, str]) -> None:
    """`python -m bench --quick` prints the machine, then one table with every row."""
    repo_root = Path(__file__).resolve().parents[2]
    result = subprocess.run([sys.executable, '-m', 'bench', '--quick', '--build-dir',
                             str(tmp_path)], cwd=repo_root, env=ros_env, capture_output=True,
                            text=True, timeout=150, check=False)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert 'cores; Python 3.11' in lines[0] and '; build: ' in lines[0]
    table = [line for line in lines if line.startswith('|')]
    header = [cell.strip() for cell in table[0].strip('|').split('|')]
    assert tuple(header) == COLUMNS
    names = [line.strip('|').split('|')[0].strip() for line in table[2:]]
    names = [name for name in names if not name.startswith(DETAIL_ROWS)]
    assert len(names) == len(EXPECTED_ROWS)
    for name, expected in zip(names, EXPECTED_ROWS, strict=True):
        assert name.startswith(expected)
    results = [line.strip('|').split('|')[-1].strip() for line in table[2:]]
    assert set(results) <= {'', 'PASS', 'MISS'}
    assert results.count('') + results.count('PASS') + results.count('MISS') == len(names)


def test_table_marks_targets() -> None:
    """Rows with a target say PASS or MISS; rows without one leave the column empty."""
    text = format_table([Row('a [us]', '1', '2 (b)', 0.5, '< 1x', True),
                         Row('c', '3', '4 (d)', float('nan'), 'none', False),
                         Row('e', '5', '6 (f)', 2.0)])
    lines = text.splitlines()
    assert lines[2].rstrip(' |').endswith('PASS') and '0.5x' in lines[2]
    assert Row('g', '1', '2', 0.5, spread='0.4-0.6x').cells()[4] == '0.4-0.6x'
    assert lines[3].rstrip(' |').endswith('MISS')
    assert lines[4].split('|')[-2].strip() == '' and '2x' in lines[4]
