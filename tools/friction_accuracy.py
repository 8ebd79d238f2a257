"""Accuracy of the online friction estimate on bags with truth: the table of docs/friction.md.

For each bag the Estimator runs over the inputs with the bag's parameter file (``<bag>.yaml``
beside an independent bag; the ``params`` of ``<bag>.expected.json`` for a scenario bag), and
the outputs are compared with the truth topics:

* ``ident``: the first time the estimate rests on an identified peak (source PEAK) after the
  driven tires passed their peak (``past_peak_intervals_s`` of ``<bag>.truth.json`` for an
  independent bag; the first PEAK for a scenario bag), how long after the tires passed it,
  and the error against the true mu 0.3 s later;
* ``dry low``: the lowest estimate over the prior while the true mu is the prior's;
* ``loads``: RMS error of the four loads in % of the true load, while gripping and while past
  the peak (independent bags).

Run: ``.venv/bin/python tools/friction_accuracy.py bags/independent/*.mcap bags/*.mcap``.
Options: ``--noise SIGMA`` adds Gaussian noise [rad/s] to the wheel speeds (seeded) and
``--quantum Q`` rounds them to multiples of Q [rad/s].
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
from collections.abc import Sequence
from pathlib import Path

from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.core.friction import FrictionSource
from tract_estimator.messages.cdr import decode
from tract_estimator.messages.layouts import layout_of
from tract_estimator.runtime import (
    Estimator,
    GearSample,
    OutputRecord,
    TorqueSample,
    WheelSpeedSample,
)

REPO = Path(__file__).resolve().parents[1]
IDENTIFY_AFTER_S = 0.3


def _params_for(bag: Path) -> Path:
    beside = bag.with_suffix('.yaml')
    if beside.is_file():
        return beside
    expected = json.loads(bag.with_suffix('.expected.json').read_text(encoding='utf-8'))
    return REPO / str(expected['params'])


def _replay(bag: Path, params: Path, noise: float, quantum: float,
            ) -> list[tuple[float, OutputRecord, tuple[float, ...], tuple[float, ...]]]:
    """(time [s], record, true traction state, true loads) per wheel-speed sample."""
    estimator = Estimator(load_params(params), load_settings(params))
    rng = random.Random(1)
    truth: dict[int, tuple[float, ...]] = {}
    loads: dict[int, tuple[float, ...]] = {}
    records: list[OutputRecord] = []
    with BagReader(bag) as reader:
        for message in reader.messages():
            layout = layout_of(message.channel.type_name)
            decoded = decode(layout, message.data) if layout else None
            if decoded is None:
                continue
            header, values = decoded
            topic = message.channel.topic.rsplit('/', 1)[-1]
            parent = message.channel.topic.rsplit('/', 2)[-2] if message.channel.topic.count(
                '/') > 1 else ''
            if parent == 'truth' and topic == 'traction_state':
                truth[header.stamp_ns] = tuple(float(value) for value in values)
            elif parent == 'truth' and topic == 'wheel_loads':
                loads[header.stamp_ns] = tuple(float(value) for value in values)
            elif parent == 'truth':
                continue
            elif topic == 'engine_torque':
                estimator.on_engine_torque(TorqueSample(header.stamp_ns, float(values[0])))
            elif topic == 'gear':
                estimator.on_gear(GearSample(header.stamp_ns, int(values[0])))
            elif topic == 'wheel_speeds':
                speeds = [float(value) + (rng.gauss(0.0, noise) if noise else 0.0)
                          for value in values]
                if quantum:
                    speeds = [round(speed / quantum) * quantum for speed in speeds]
                records.append(estimator.on_wheel_speeds(WheelSpeedSample(
                    header.stamp_ns, (speeds[0], speeds[1], speeds[2], speeds[3]))).record)
    start = records[0].stamp_ns
    return [((record.stamp_ns - start) * 1e-9, record, truth.get(record.stamp_ns, ()),
             loads.get(record.stamp_ns, ())) for record in records]


def _rms_pct(errors: list[float]) -> str:
    if not errors:
        return '-'
    return f'{100.0 * math.sqrt(sum(error * error for error in errors) / len(errors)):.1f}'


def bag_row(bag: Path, noise: float = 0.0, quantum: float = 0.0) -> str:
    """One markdown table row for ``bag``."""
    params = _params_for(bag)
    samples = _replay(bag, params, noise, quantum)
    prior = load_params(params).road.friction_coefficient
    summary_path = bag.with_suffix('.truth.json')
    intervals: list[list[float]] = []
    if summary_path.is_file():
        intervals = json.loads(summary_path.read_text(encoding='utf-8'))[
            'past_peak_intervals_s']
    else:
        first = next((time for time, record, _, _ in samples
                      if record.friction_source is FrictionSource.PEAK), None)
        intervals = [[first, samples[-1][0]]] if first is not None else []
    idents = []
    for start, _ in intervals:
        found = next((time for time, record, _, _ in samples
                      if time >= start and record.friction_source is FrictionSource.PEAK), None)
        later = next(((record, truth) for time, record, truth, _ in samples
                      if time >= start + IDENTIFY_AFTER_S and truth), None)
        if found is None or later is None:
            idents.append('none')
            continue
        record, truth = later
        error = record.friction_coefficient / truth[5] - 1.0
        idents.append(f'{truth[5]:.2f}: +{found - start:.2f} s, {100.0 * error:+.0f} %')
    # Before the first identification: tires gripping on the prior's road (a false alarm).
    first_peak = next((time for time, record, _, _ in samples
                       if record.friction_source is FrictionSource.PEAK), math.inf)
    dry = [record.friction_coefficient / prior for time, record, truth, _ in samples
           if truth and abs(truth[5] - prior) < 1e-6 and time < first_peak]
    grip: list[float] = []
    spin: list[float] = []
    for time, record, _, true_loads in samples:
        if not true_loads:
            continue
        target = spin if any(start <= time <= end for start, end in intervals) else grip
        target.extend(estimate / true - 1.0
                      for estimate, true in zip(record.wheel_loads_n, true_loads, strict=True))
    dry_low = f'{min(dry):.2f}' if dry else '-'
    return (f'| `{bag.stem}` | {"; ".join(idents) or "no spin"} | {dry_low} | '
            f'{_rms_pct(grip)} | {_rms_pct(spin) if summary_path.is_file() else "-"} |')


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table for the bags given."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('bags', nargs='+', type=Path)
    parser.add_argument('--noise', type=float, default=0.0, metavar='SIGMA')
    parser.add_argument('--quantum', type=float, default=0.0, metavar='Q')
    arguments = parser.parse_args(argv)
    print('| bag | identified (true mu: delay after passing the peak, error 0.3 s later) '
          '| dry low | loads grip RMS % | loads spin RMS % |')
    print('|---|---|---|---|---|')
    for bag in arguments.bags:
        print(bag_row(bag, arguments.noise, arguments.quantum))
    return 0


if __name__ == '__main__':
    sys.exit(main())
