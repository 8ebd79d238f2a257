"""``python -m bench.ab OTHER_TREE``: this checkout's replay and bag I/O against another's, A/B.

Both checkouts run in fresh interpreters of this virtual environment, each with its own tree
first on ``PYTHONPATH``, in alternating order for ``--rounds`` rounds; each child reports the
best of 5 of: ``replay_offline`` of the committed simulator bag and of a 60 s synthetic bag
(what ``bench.replay_throughput`` times), writing 60,000 messages with ``BagWriter`` and reading
the synthetic bag with ``BagReader``. The table gives each checkout's best over the rounds and
the ratio of times, this / other (below 1: this checkout is faster). Alternating and taking
the best makes the ratio fair on a shared machine; it does not make the absolute times so.

Example: compare with main::

    git archive main | tar -x -C /tmp/main-tree
    .venv/bin/python -m bench.ab /tmp/main-tree --rounds 6
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / 'config' / 'gillespie_rwd.yaml'
SIM_BAG = ROOT / 'bags' / 'shifts_all_gears.mcap'
REPEAT = 5


def child(synthetic: Path, scratch: Path) -> dict[str, float | str]:
    """The best-of-REPEAT times [s] of the four measurements, with the code on the path.

    Also ``module``: where ``tract_estimator`` was imported from.
    """
    from tract_estimator.bag.mcap_bag import BagReader, BagWriter, OfferedQos
    from tract_estimator.config.params_file import load_params
    from tract_estimator.messages.cdr import encode_wheel_quad
    from tract_estimator.replay import replay_offline

    params = load_params(PARAMS)
    data = [encode_wheel_quad(1_000_000_000 + index, 'base_link', (1.0, 2.0, 3.0, 4.0))
            for index in range(50)]

    def write() -> None:
        with BagWriter(scratch / 'written.mcap') as writer:
            ids = [writer.add_topic(f'/t{number}', 'tract_estimator_msgs/msg/WheelSpeeds',
                                    qos=OfferedQos.SENSOR_DATA) for number in range(3)]
            for index in range(60_000):
                writer.write(ids[index % 3], 1_000_000 * index, data[index % 50])

    def read() -> None:
        with BagReader(synthetic) as reader:
            for _ in reader.messages():
                pass

    cases = {'replay: shifts_all_gears.mcap': lambda: replay_offline(
                 SIM_BAG, params, scratch / 'replayed.mcap'),
             'replay: synthetic 60 s': lambda: replay_offline(
                 synthetic, params, scratch / 'replayed.mcap'),
             'BagWriter: 60,000 messages': write,
             'BagReader: synthetic 60 s': read}
    import tract_estimator

    best: dict[str, float | str] = {'module': tract_estimator.__file__ or ''}
    for name, run in cases.items():
        times = []
        for _ in range(REPEAT):
            start = time.perf_counter()
            run()
            times.append(time.perf_counter() - start)
        best[name] = min(times)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    """Alternate the two checkouts and print the table."""
    parser = argparse.ArgumentParser(prog='python -m bench.ab', description=__doc__)
    parser.add_argument('other', type=Path,
                        help='the other checkout (a tree with tract_estimator/)')
    parser.add_argument('--rounds', type=int, default=6, help='rounds of both (default 6)')
    parser.add_argument('--build-dir', type=Path, default=ROOT / 'build' / 'bench')
    parser.add_argument('--child', nargs=2, type=Path, help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    if options.child is not None:
        print(json.dumps(child(*options.child)))
        return 0
    from bench.synthetic import cached_bag

    synthetic = cached_bag(options.build_dir, duration_s=60.0)
    trees = {'this': ROOT, 'other': options.other.resolve()}
    results: dict[str, dict[str, list[float]]] = {name: {} for name in trees}
    for number in range(options.rounds):
        order = list(trees.items()) if number % 2 == 0 else list(reversed(trees.items()))
        for name, tree in order:
            scratch = options.build_dir / f'ab-{name}'
            scratch.mkdir(parents=True, exist_ok=True)
            # By file, not ``-m``: the other tree's ``bench`` package must not hide this one.
            done = subprocess.run(
                [sys.executable, str(Path(__file__).resolve()), str(options.other), '--child',
                 str(synthetic), str(scratch)], env={**os.environ, 'PYTHONPATH': str(tree)},
                cwd=tree, capture_output=True, text=True, check=True)
            report = json.loads(done.stdout)
            module = str(report.pop('module'))
            if not module.startswith(str(tree)):
                raise RuntimeError(f'{name}: tract_estimator came from {module}, not {tree}')
            for case, seconds in report.items():
                results[name].setdefault(case, []).append(float(seconds))
    print('| measurement | this [ms] | other [ms] | this / other |\n| --- | --- | --- | --- |')
    for case, times in results['this'].items():
        mine, theirs = min(times), min(results['other'][case])
        print(f'| {case} | {mine * 1000:.1f} | {theirs * 1000:.1f} | {mine / theirs:.3f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
