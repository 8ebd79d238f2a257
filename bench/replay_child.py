"""``python -m bench.replay_child BAG PARAMS OUT [REPEAT]``: library replays, then a JSON line.

Run in a fresh interpreter by :func:`bench.replay_throughput.replay_in_child`; the peak resident
set it prints (``VmHWM`` of ``/proc/self/status``, reset by exec) is that of this replay alone,
the wall time the best of ``REPEAT`` replays (1 by default).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from tract_estimator.config.params_file import load_params
from tract_estimator.replay import replay_offline


def main(argv: list[str]) -> int:
    """Replay ``argv[0]`` with the parameters ``argv[1]`` into ``argv[2]``; print a summary."""
    bag, params_path, out = argv[:3]
    repeat = int(argv[3]) if len(argv) > 3 else 1
    params = load_params(params_path)
    wall_s = float('inf')
    for _ in range(repeat):
        Path(out).unlink(missing_ok=True)  # a new file each time (bench.replay_throughput)
        start = time.perf_counter()
        summary = replay_offline(bag, params, out)
        wall_s = min(wall_s, time.perf_counter() - start)
    peak_kib = next(int(line.split()[1]) for line in
                    Path('/proc/self/status').read_text().splitlines()
                    if line.startswith('VmHWM:'))
    print(json.dumps({'messages': summary.copied_messages, 'outputs': summary.outputs,
                      'wall_s': wall_s, 'peak_rss_kib': peak_kib}))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
