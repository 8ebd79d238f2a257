"""The replay's running summary against a plain reference computed from the full tables.

The reference below is a second, deliberately simple implementation of the summary's
definitions (lists, ``statistics.median``, a nearest-stamp search per output) over the rows a
:class:`ReplayLog` keeps; the running totals must give the same numbers bit for bit.
"""

from __future__ import annotations

import bisect
import itertools
import math
import statistics
from pathlib import Path
from typing import Any

import pytest

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.config.params_file import load_params
from tract_estimator.core.friction import FrictionSource
from tract_estimator.messages.cdr import encode_engine_torque, encode_gear_state, encode_wheel_quad
from tract_estimator.messages.outputs import WHEEL_NAMES
from tract_estimator.messages.topics import INPUT_TOPICS
from tract_estimator.replay import ReplayLog, replay_offline
from tract_estimator.replay.golden import read_expectation
from tract_estimator.replay.summary import (
    TRUTH_MATCH_TOLERANCE_NS,
    ReplaySummary,
    SummaryAccumulator,
    WheelLoadError,
)
from tract_estimator.runtime import InputName, OutputRecord, Status
from tract_estimator.sim.scenarios import SCENARIOS


def _load_errors(log: ReplayLog, ok_rows: list[int]) -> tuple[int, tuple[WheelLoadError, ...]]:
    truth = sorted(log.tables['truth/wheel_loads'].rows, key=lambda row: row[1])
    truth_stamps = [row[1] for row in truth]
    estimates = log.tables['wheel_loads'].rows
    pairs: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    for index in ok_rows:
        row = estimates[index]
        position = bisect.bisect_left(truth_stamps, row[1])
        best = None
        for candidate in (position - 1, position):
            if 0 <= candidate < len(truth) and abs(truth_stamps[candidate] - row[1]) <= (
                    TRUTH_MATCH_TOLERANCE_NS) and (best is None or abs(
                        truth_stamps[candidate] - row[1]) < abs(truth_stamps[best] - row[1])):
                best = candidate
        if best is not None:
            pairs.append((row[2:], truth[best][2:]))
    if not pairs:
        return 0, ()
    errors = []
    for wheel_index, wheel in enumerate(WHEEL_NAMES):
        diffs = [estimate[wheel_index] - true[wheel_index] for estimate, true in pairs]
        mean_true = statistics.fmean(true[wheel_index] for _, true in pairs)
        rms = math.sqrt(statistics.fmean(diff * diff for diff in diffs))
        largest = max(abs(diff) for diff in diffs)
        scale = 100.0 / mean_true if mean_true > 0.0 else math.nan
        errors.append(WheelLoadError(wheel=wheel, rms_n=rms, max_n=largest,
                                     rms_pct=rms * scale, max_pct=largest * scale))
    return len(pairs), tuple(errors)


def reference_summary(log: ReplayLog, like: ReplaySummary) -> dict[str, Any]:
    """The summary's numbers from the full tables (``like`` gives what tables do not hold)."""
    state, cap = log.tables['traction_state'], log.tables['torque_cap']
    stamps = [row[1] for row in state.rows]
    gaps = [(later - earlier) * 1e-9 for earlier, later in itertools.pairwise(stamps)]
    durations = [*gaps, statistics.median(gaps) if gaps else 0.0] if stamps else []
    margins = state.column('margin')
    status = [int(value) for value in state.column('status')]
    ok_rows = [index for index, value in enumerate(status) if value == Status.OK]
    min_margin = min((margins[index] for index in ok_rows), default=None)
    min_time = None
    if min_margin is not None:
        first = next(index for index in ok_rows if margins[index] == min_margin)
        min_time = log.time_s(stamps[first])
    compared, load_errors = _load_errors(log, ok_rows)
    inputs = [row[0] for name in InputName for row in log.tables[name.value].rows]
    return ReplaySummary(
        bag=like.bag, output=like.output, namespace=like.namespace,
        duration_s=(max(inputs) - min(inputs)) * 1e-9 if inputs else 0.0,
        input_messages={name.value: len(log.tables[name.value].rows) for name in InputName},
        copied_messages=like.copied_messages, outputs=len(state.rows),
        status_counts={member.name.lower(): status.count(member) for member in Status},
        min_margin=min_margin, min_margin_time_s=min_time,
        time_over_limit_s=sum(durations[index] for index in ok_rows if margins[index] < 0.0),
        cap_active_s=sum(duration for duration, flag in zip(durations, cap.column('active'),
                                                            strict=True) if flag),
        truth_compared=compared, load_errors=load_errors,
        interrupted=like.interrupted).as_dict()


@pytest.mark.parametrize('name', [scenario.name for scenario in SCENARIOS])
def test_running_summary_equals_the_reference(repo_root: Path, tmp_path: Path,
                                              name: str) -> None:
    """Every committed bag: the running summary is the reference's, and a log changes nothing."""
    expected = read_expectation(repo_root / 'bags' / f'{name}.expected.json')
    params = load_params(repo_root / expected['params'])
    bag = repo_root / 'bags' / f'{name}.mcap'
    log = ReplayLog()
    logged = replay_offline(bag, params, tmp_path / 'a.mcap', log=log)
    running = replay_offline(bag, params, tmp_path / 'b.mcap')
    assert running.as_dict() | {'output': ''} == logged.as_dict() | {'output': ''}
    assert logged.as_dict() == reference_summary(log, logged)
    assert logged.truth_compared > 0
    assert (tmp_path / 'a.mcap').read_bytes() == (tmp_path / 'b.mcap').read_bytes()


def _odd_bag(path: Path) -> Path:
    """Stale and rejected inputs, jittered stamps, a zero stamp, a long gap, cap active."""
    with BagWriter(path) as writer:
        ids = {name: writer.add_topic(f'/{name}', type_name, qos=OfferedQos.SENSOR_DATA)
               for name, type_name in INPUT_TOPICS.items()}
        start = 1_000_000_000_000
        for index in range(400):
            stamp = start + index * 10_000_000 + (index * 7919) % 3_000_000
            if index >= 350:  # a 3 s silence: a stamp gap beyond 32-bit nanoseconds
                stamp += 3_000_000_000
            if index > 20 and not 150 < index < 220:  # torque missing for a while: STALE
                torque = math.nan if index % 37 == 0 else 900.0 * (index % 3)
                writer.write(ids['engine_torque'], stamp, encode_engine_torque(stamp, 'b',
                                                                               torque))
            writer.write(ids['gear'], stamp + 1, encode_gear_state(stamp, 'b',
                                                                   9 if index % 53 == 0 else 1))
            speed = 5.0 + 0.1 * index
            writer.write(ids['wheel_speeds'], stamp + 2, encode_wheel_quad(
                0 if index == 300 else stamp, 'b', (speed, speed, speed * 1.5, speed * 1.2)))
    return path


def test_running_summary_equals_the_reference_on_odd_inputs(repo_root: Path,
                                                            tmp_path: Path) -> None:
    """STALE and INVALID outputs, negative margins and an active cap: still the same numbers."""
    params = load_params(repo_root / 'config' / 'gillespie_rwd.yaml')
    bag = _odd_bag(tmp_path / 'odd.mcap')
    log = ReplayLog()
    logged = replay_offline(bag, params, tmp_path / 'a.mcap', log=log)
    assert logged.status_counts['stale'] and logged.status_counts['invalid']
    assert logged.time_over_limit_s > 0.0 and logged.cap_active_s > 0.0
    assert logged.as_dict() == reference_summary(log, logged)


def _record(stamp_s: float, *, margin: float, status: Status = Status.OK,
            active: bool = False) -> OutputRecord:
    return OutputRecord(
        stamp_ns=round(stamp_s * 1e9), status=status, wheel_loads_n=(1.0, 2.0, 3.0, 4.0),
        drive_force_n=1.0, traction_limit_n=1.0, margin=margin, speed_mps=0.0,
        accel_mps2=0.0, friction_coefficient=0.8, slip_ratio=(0.0, 0.0, 0.0, 0.0),
        torque_cap_nm=1.0, cap_active=active, engine_torque_nm=0.0, gear=1, friction_std=0.1,
        friction_lower_bound=0.0, friction_utilization=0.0,
        friction_source=FrictionSource.PRIOR)


def test_durations_weight_each_output_by_the_next_gap() -> None:
    """Hand-computed: gaps 0.1, 0.2, 0.1 s and the median gap for the last output."""
    summary = SummaryAccumulator(compare_truth=False)
    for record in (_record(0.0, margin=-0.5, active=True), _record(0.1, margin=0.2),
                   _record(0.3, margin=-0.1, status=Status.STALE, active=True),
                   _record(0.4, margin=-0.25, active=True)):
        summary.add_output(record)
    result = summary.summary(bag='b', output='o', namespace='', interrupted=False)
    assert result.outputs == 4
    assert result.status_counts == {'ok': 3, 'stale': 1, 'invalid': 0}
    assert result.min_margin == -0.5
    # Over the limit: first (0.1 s) and last (median of 0.1, 0.2, 0.1 = 0.1 s) outputs; the
    # STALE one does not count. Cap active: first 0.1 + third 0.1 + last 0.1.
    assert result.time_over_limit_s == pytest.approx(0.2, abs=1e-12)
    assert result.cap_active_s == pytest.approx(0.3, abs=1e-12)
