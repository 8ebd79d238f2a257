"""``tract fleet`` at scale: throughput with one and two workers, memory for 10 and 200 bags.

Throughput: bags per second of :func:`tract_estimator.fleet.run_fleet` on an embedded cluster
of one worker process and of two, on the same synthetic bags, timed from the first submission
to the written tables (the clusters are started and warmed up first: start-up, about 2 s, is
paid once per run whatever the fleet's size), best of two alternating runs each. Scaling: the
two-worker rate over the one-worker rate.

Memory: peak resident set (``VmHWM``) of the client and of its worker, in a fresh process
(:mod:`bench.fleet_child`) running the fleet over 10 and over 200 copies of a small bag.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from bench import synthetic
from bench.table import Row, checked

if TYPE_CHECKING:
    from tract_estimator.fleet.run import FleetCluster
    from tract_estimator.fleet.sources import BagJob

SCALING_TARGET = 1.7
"""Target: two workers replay at least this many times the bags per second of one."""
MEMORY_TARGET = 1.10
"""Target: peak RSS for the large fleet within this factor of the small one's."""


def fleet_bags(directory: Path, *, count: int, duration_s: float) -> list[Path]:
    """``count`` copies of one synthetic bag of ``duration_s`` under ``directory`` (cached)."""
    source = synthetic.cached_bag(directory, duration_s=duration_s)
    folder = directory / f'fleet-{duration_s:g}s'
    folder.mkdir(parents=True, exist_ok=True)
    bags = []
    for index in range(count):
        bag = folder / f'bag-{index:04d}.mcap'
        if not bag.is_file():
            shutil.copyfile(source, bag)
        bags.append(bag)
    return bags


@dataclass(frozen=True, slots=True)
class FleetThroughput:
    """One timed fleet run.

    Attributes:
        workers: Worker processes.
        bags: Bags replayed.
        recorded_s: Their recording time [s].
        wall_s: Wall time from the first submission to the written tables [s].
        task_s: Mean wall time of one task on its worker [s] (``replay_s``): longer with more
            workers when they compete for the cores with each other or with other work.
    """

    workers: int
    bags: int
    recorded_s: float
    wall_s: float
    task_s: float

    @property
    def bags_per_s(self) -> float:
        """Bags replayed per second of wall time."""
        return self.bags / self.wall_s


def _timed_run(cluster: FleetCluster, jobs: list[BagJob], out_dir: Path,
               workers: int) -> FleetThroughput:
    from tract_estimator.fleet import FleetSettings, run_fleet

    shutil.rmtree(out_dir, ignore_errors=True)
    start = time.perf_counter()
    result = run_fleet(jobs, FleetSettings(out_dir=out_dir), client=cluster.client)
    wall_s = time.perf_counter() - start
    errors = [error for error in result.bags.column('error').to_pylist() if error]
    if errors:
        raise RuntimeError(f'fleet benchmark: {len(errors)} bags failed: {errors[0]}')
    task_s = result.bags.column('replay_s').to_pylist()
    return FleetThroughput(workers=workers, bags=result.bags.num_rows,
                           recorded_s=result.recorded_s, wall_s=wall_s,
                           task_s=sum(task_s) / len(task_s))


def measure_scaling(bags: list[Path], params: Path, *,
                    repeat: int = 2) -> tuple[FleetThroughput, FleetThroughput]:
    """The fleet over ``bags`` on one worker process and on two; the best of ``repeat`` each.

    Both clusters are started (and warmed up: every worker imports the replay and runs a bag)
    before anything is timed, and the runs alternate, one worker then two, so that a change
    of the machine's load during the benchmark weighs on both alike.
    """
    from tract_estimator.fleet import FleetSettings, jobs_from_arguments, run_fleet
    from tract_estimator.fleet.run import FleetCluster

    jobs = jobs_from_arguments([str(bag) for bag in bags], str(params))
    with tempfile.TemporaryDirectory(prefix='bench-fleet-') as folder:
        clusters = {workers: FleetCluster(FleetSettings(out_dir=Path(folder), workers=workers))
                    for workers in (1, 2)}
        try:
            for workers, cluster in clusters.items():
                run_fleet(jobs[:workers], FleetSettings(out_dir=Path(folder) / 'warm'),
                          client=cluster.client)
            best: dict[int, FleetThroughput] = {}
            for _ in range(repeat):
                for workers, cluster in clusters.items():
                    run = _timed_run(cluster, jobs, Path(folder) / 'run', workers)
                    if workers not in best or run.wall_s < best[workers].wall_s:
                        best[workers] = run
        finally:
            for cluster in clusters.values():
                cluster.close()
    return best[1], best[2]


def throughput_rows(one: FleetThroughput, two: FleetThroughput) -> list[Row]:
    """Bags per second with one worker, and two workers against one."""
    return [
        Row(f'fleet: 1 worker, {one.bags} bags [bags/s]', f'{one.bags_per_s:.2f}',
            f'{one.recorded_s / one.wall_s:,.0f}x real time', float('nan')),
        checked(f'fleet: 2 workers, {two.bags} bags [bags/s]', f'{two.bags_per_s:.2f}',
                f'{one.bags_per_s:.2f} (1 worker)', two.bags_per_s / one.bags_per_s,
                target=f'>= {SCALING_TARGET:g}x', test=lambda ratio: ratio >= SCALING_TARGET),
        Row('fleet: 2 workers, mean task time [s]', f'{two.task_s:.3f}',
            f'{one.task_s:.3f} (1 worker)', two.task_s / one.task_s),
    ]


@dataclass(frozen=True, slots=True)
class FleetMemory:
    """Peak resident sets of one fleet run in a fresh process.

    Attributes:
        bags: Bags in the fleet.
        client_mib: The client's peak RSS [MiB].
        worker_mib: Its one worker's peak RSS [MiB].
        wall_s: Wall time of the run, cluster start-up included [s].
    """

    bags: int
    client_mib: float
    worker_mib: float
    wall_s: float


def memory_in_child(bags: list[Path], params: Path) -> FleetMemory:
    """Run the fleet over ``bags`` in a fresh interpreter with one worker; its peak RSS."""
    with tempfile.TemporaryDirectory(prefix='bench-fleet-rss-') as folder:
        process = subprocess.run(
            [sys.executable, '-m', 'bench.fleet_child', str(params), folder,
             *map(str, bags)], capture_output=True, text=True, check=False,
            cwd=Path(__file__).resolve().parent.parent)
    if process.returncode != 0:
        raise RuntimeError(f'fleet memory run failed ({process.returncode}): '
                           f'{process.stderr.strip()[-500:]}')
    report = json.loads(process.stdout.strip().splitlines()[-1])
    return FleetMemory(bags=len(bags), client_mib=report['client_kib'] / 1024.0,
                       worker_mib=report['worker_kib'] / 1024.0, wall_s=report['wall_s'])


def memory_rows(large: FleetMemory, small: FleetMemory) -> list[Row]:
    """Client and worker peak RSS for the large fleet against the small one."""
    return [
        checked(f'fleet: client peak RSS, {large.bags} bags [MiB]', f'{large.client_mib:.1f}',
                f'{small.client_mib:.1f} ({small.bags} bags)',
                large.client_mib / small.client_mib, target=f'<= {MEMORY_TARGET:.2f}x',
                test=lambda ratio: ratio <= MEMORY_TARGET),
        checked(f'fleet: worker peak RSS, {large.bags} bags [MiB]', f'{large.worker_mib:.1f}',
                f'{small.worker_mib:.1f} ({small.bags} bags)',
                large.worker_mib / small.worker_mib, target=f'<= {MEMORY_TARGET:.2f}x',
                test=lambda ratio: ratio <= MEMORY_TARGET),
    ]
