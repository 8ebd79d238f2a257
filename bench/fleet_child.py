"""``python -m bench.fleet_child PARAMS OUT_DIR BAG...``: one fleet run, then a JSON line.

Run in a fresh interpreter by :func:`bench.fleet_scale.memory_in_child`: an embedded cluster of
one worker process replays the bags; the line reports this client's peak resident set and the
worker's (``VmHWM`` of each process's ``/proc/self/status``).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def peak_rss_kib() -> int:
    """This process's peak resident set [KiB]."""
    return next(int(line.split()[1]) for line in
                Path('/proc/self/status').read_text().splitlines()
                if line.startswith('VmHWM:'))


def main(argv: list[str]) -> int:
    """Run the fleet of ``argv[2:]`` with the parameters ``argv[0]``; print the peaks."""
    from tract_estimator.fleet import FleetSettings, jobs_from_arguments, run_fleet
    from tract_estimator.fleet.run import FleetCluster

    params, out_dir, *bags = argv
    start = time.perf_counter()
    settings = FleetSettings(out_dir=Path(out_dir), workers=1)
    cluster = FleetCluster(settings)
    try:
        result = run_fleet(jobs_from_arguments(bags, params), settings, client=cluster.client)
        worker_kib = max(cluster.client.run(peak_rss_kib).values())
    finally:
        cluster.close()
    print(json.dumps({'bags': result.bags.num_rows, 'client_kib': peak_rss_kib(),
                      'worker_kib': worker_kib, 'wall_s': time.perf_counter() - start}))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
