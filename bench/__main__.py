"""``python -m bench``: run the benchmarks and print one table (``make bench``).

``--quick`` runs each benchmark in a tiny configuration (seconds, for the smoke test); the
figures are then meaningless, only the table's shape is.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from bench import (
    core_cost,
    fleet_scale,
    node_latency,
    node_profile,
    replay_throughput,
    synthetic,
)
from bench.table import Row, format_table
from tract_estimator.compiled import build_status

SECTIONS = ('core', 'replay', 'memory', 'fleet', 'node', 'profile')
ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / 'config' / 'gillespie_rwd.yaml'
SIM_BAG = ROOT / 'bags' / 'shifts_all_gears.mcap'


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def run(sections: Sequence[str], *, quick: bool, build_dir: Path) -> list[Row]:
    """Run the chosen sections; their rows in table order."""
    rows: list[Row] = []
    build_dir.mkdir(parents=True, exist_ok=True)
    if 'core' in sections:
        _log('core: scalar evaluation ...')
        cost = core_cost.measure(PARAMS, number=200 if quick else 20_000,
                                 repeat=2 if quick else 5)
        rows += core_cost.rows(cost)
    short_s, long_s = (2.0, 6.0) if quick else (60.0, 3600.0)
    if 'replay' in sections:
        _log('replay: committed simulator bag and synthetic minute ...')
        repeat = 1 if quick else 3
        rows += replay_throughput.throughput_rows(replay_throughput.measure(
            f'{SIM_BAG.name} (sim, truth)', SIM_BAG, PARAMS, build_dir / 'replay-out.mcap',
            repeat=repeat))
        short_bag = synthetic.cached_bag(build_dir, duration_s=short_s)
        rows += replay_throughput.throughput_rows(replay_throughput.measure(
            f'synthetic {short_s:g} s (inputs only)', short_bag, PARAMS,
            build_dir / 'replay-out.mcap', repeat=repeat))
    if 'memory' in sections:
        _log(f'memory: synthetic {long_s:g} s bag (written once, cached in {build_dir}) ...')
        start = time.perf_counter()
        long_bag = synthetic.cached_bag(build_dir, duration_s=long_s)
        short_bag = synthetic.cached_bag(build_dir, duration_s=short_s)
        _log(f'memory: bags ready in {time.perf_counter() - start:.1f} s; replaying each in a '
             'fresh process ...')
        short = replay_throughput.replay_in_child(short_bag, PARAMS, build_dir / 'rss-out.mcap')
        long = replay_throughput.replay_in_child(long_bag, PARAMS, build_dir / 'rss-out.mcap')
        _log(f'memory: long replay {long.messages} messages in {long.wall_s:.1f} s')
        rows += replay_throughput.memory_rows(long, short, long_label=f'{long_s:g} s bag',
                                              short_label=f'{short_s:g} s bag')
    if 'fleet' in sections:
        count, seconds = (4, 2.0) if quick else (24, 30.0)
        _log(f'fleet: {count} bags of {seconds:g} s on 1 and on 2 worker processes (load '
             f'average {os.getloadavg()[0]:.1f}) ...')
        bags = fleet_scale.fleet_bags(build_dir, count=count, duration_s=seconds)
        one, two = fleet_scale.measure_scaling(bags, PARAMS, repeat=1 if quick else 2)
        rows += fleet_scale.throughput_rows(one, two)
        small_count, large_count = (3, 6) if quick else (10, 200)
        _log(f'fleet: peak RSS for {small_count} and {large_count} bags, each run in a fresh '
             'process ...')
        many = fleet_scale.fleet_bags(build_dir, count=large_count, duration_s=2.0)
        small = fleet_scale.memory_in_child(many[:small_count], PARAMS)
        large = fleet_scale.memory_in_child(many, PARAMS)
        rows += fleet_scale.memory_rows(large, small)
    if 'node' in sections:
        count = 100 if quick else 5000
        repeats = 1 if quick else 3
        _log(f'node: {repeats} repeats of relay and node, {count} wheel speeds at 100 Hz and '
             f'at 1 kHz each ...')
        rows += node_latency.rows(node_latency.measure(
            PARAMS, slow_count=count, fast_count=count, repeats=repeats, log=_log))
    if 'profile' in sections:
        count = 300 if quick else 5000
        warmup = 100 if quick else 500
        _log(f'profile: the relay, the node, the lean relay, in process at 1 kHz, {count} '
             'wheel speeds ...')
        relay = node_profile.run_in_child(1000.0, count, warmup=warmup, target='relay')
        node = node_profile.run_in_child(1000.0, count, warmup=warmup)
        lean = node_profile.run_in_child(1000.0, count, warmup=warmup, target='lean')
        rows += node_profile.rows(node, relay, lean)
    return rows


def machine_line() -> str:
    """CPU model, cores, Python and rclpy versions and the RMW, for the record."""
    from importlib.metadata import PackageNotFoundError, version

    model = 'unknown CPU'
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    try:
        rclpy_version = version('rclpy')
    except PackageNotFoundError:
        rclpy_version = 'unknown'
    from rclpy.utilities import get_rmw_implementation_identifier

    rmw = get_rmw_implementation_identifier()
    return (f'{model}; {os.cpu_count()} cores; Python {platform.python_version()}; '
            f'rclpy {rclpy_version}; {rmw}; build: {build_status()}')


def child_build_status() -> str:
    """What a process started now would run (the node and relay children are such processes)."""
    result = subprocess.run(
        [sys.executable, '-c', 'from tract_estimator.compiled import build_status; '
         'print(build_status())'], capture_output=True, text=True, check=False, cwd=ROOT)
    return result.stdout.strip() or f'unknown (exit {result.returncode})'


def build_warning(own: str, at_start: str, at_end: str) -> str:
    """A line saying the children may have run another build than this process; '' if none.

    The compiled build is used only while it matches every source (``compiled.py``): a source
    edited after ``make setup`` makes processes started later import the Python source.
    """
    if own == at_start == at_end:
        return ''
    return (f'WARNING: the build changed: this process runs {own}; a process started at the '
            f'beginning of the run ran {at_start}, one started at its end {at_end} (a source '
            'edited since make setup?): the figures of the processes started during the run '
            'may be of the Python source')


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the options, run, print the table."""
    parser = argparse.ArgumentParser(prog='python -m bench', description=__doc__)
    parser.add_argument('--quick', action='store_true',
                        help='tiny configurations: proves the benchmarks run, measures nothing')
    parser.add_argument('--sections', default=','.join(SECTIONS),
                        help=f'comma-separated subset of {",".join(SECTIONS)}')
    parser.add_argument('--build-dir', type=Path, default=ROOT / 'build' / 'bench',
                        help='where synthetic bags are cached and outputs written')
    options = parser.parse_args(argv)
    sections = [name for name in options.sections.split(',') if name]
    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        parser.error(f'unknown sections: {", ".join(unknown)}')
    start = time.perf_counter()
    at_start = child_build_status()
    rows = run(sections, quick=options.quick, build_dir=options.build_dir)
    warning = build_warning(build_status(), at_start, child_build_status())
    print(machine_line())
    if warning:
        print(warning)
        _log(warning)
    print()
    print(format_table(rows))
    _log(f'bench: {time.perf_counter() - start:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
