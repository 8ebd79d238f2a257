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
from typing import TYPE_CHECKING, Any

import pytest

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.config.params_file import load_params
from tract_estimator.core.friction import FrictionSource
from tract_estimator.messages.cdr import encode_engine_torque, encode_gear_state, encode_wheel_quad
from tract_estimator.messages.outputs import WHEEL_NAMES
from tract_estimator.messages.topics import INPUT_TOPICS
from tract_estimator.prototype.loop import driven_wheels
from tract_estimator.replay import ReplayLog, ReplaySettings, replay_offline
from tract_estimator.replay.golden import read_expectation
from tract_estimator.replay.summary import (
    TRUTH_MATCH_TOLERANCE_NS,
    EventKind,
    FrictionIdentification,
    ReplayEvent,
    ReplaySummary,
    SummaryAccumulator,
    SummarySettings,
    WheelLoadError,
)
from tract_estimator.runtime import InputName, OutputRecord, Status
from tract_estimator.sim.scenarios import SCENARIOS

if TYPE_CHECKING:
    from tract_estimator.core.params import TractionParams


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


def _drive_slips(log: ReplayLog, driven: tuple[bool, ...]) -> list[float]:
    """Per output: the largest driven-wheel slip, sign turned for reverse gears."""
    state, cap = log.tables['traction_state'], log.tables['torque_cap']
    slips = zip(*(state.column(f'slip_ratio_{wheel}') for wheel in WHEEL_NAMES), strict=True)
    return [max((-slip if gear < 0 else slip) for slip, is_driven in zip(quad, driven,
                                                                          strict=True)
                if is_driven)
            for quad, gear in zip(slips, cap.column('gear'), strict=True)]


def _reference_events(log: ReplayLog, members: dict[EventKind, list[bool]],
                      slips: list[float], median_s: float) -> tuple[ReplayEvent, ...]:
    """Every run of member outputs of each kind, by start and then kind."""
    state, cap = log.tables['traction_state'], log.tables['torque_cap']
    friction = log.tables['friction_estimate']
    stamps = [int(row[1]) for row in state.rows]
    margins, speeds = state.column('margin'), state.column('speed_mps')
    gears = cap.column('gear')
    mus, stds = friction.column('friction_coefficient'), friction.column('friction_std')
    events: list[tuple[int, int, ReplayEvent]] = []
    for order, (kind, inside) in enumerate(members.items()):
        position = 0
        for member, group in itertools.groupby(inside):
            length = len(list(group))
            rows = range(position, position + length)
            position += length
            if not member:
                continue
            start, after = rows[0], rows[-1] + 1
            if after < len(stamps):
                end_s = log.time_s(stamps[after])
                duration = (stamps[after] - stamps[start]) * 1e-9
            else:
                end_s = log.time_s(stamps[-1]) + median_s
                duration = (stamps[-1] - stamps[start]) * 1e-9 + median_s
            lowest = min(rows, key=lambda row: (mus[row], row))
            events.append((stamps[start], order, ReplayEvent(
                kind=kind.value, start_s=log.time_s(stamps[start]), end_s=end_s,
                duration_s=duration, outputs=length, gear=int(gears[start]),
                speed_mps=speeds[start], min_margin=min(margins[row] for row in rows),
                peak_slip=max(slips[row] for row in rows), friction_coefficient=mus[lowest],
                friction_std=stds[lowest])))
    return tuple(event for _, _, event in sorted(events, key=lambda item: item[:2]))


def _reference_identifications(log: ReplayLog,
                               prior: float) -> tuple[FrictionIdentification, ...]:
    """Every run of outputs with source PEAK: its start and its last value."""
    friction, state = log.tables['friction_estimate'], log.tables['traction_state']
    stamps = [row[1] for row in state.rows]
    sources = [FrictionSource(int(value)) for value in friction.column('source')]
    mus, stds = friction.column('friction_coefficient'), friction.column('friction_std')
    found = []
    for index, source in enumerate(sources):
        if source is not FrictionSource.PEAK or (index and sources[index - 1] is source):
            continue
        last = index
        while last + 1 < len(sources) and sources[last + 1] is FrictionSource.PEAK:
            last += 1
        before = (mus[index - 1], sources[index - 1]) if index else (prior,
                                                                      FrictionSource.PRIOR)
        found.append(FrictionIdentification(
            time_s=log.time_s(stamps[index]), friction_coefficient=mus[last],
            friction_std=stds[last], source='peak', previous_friction_coefficient=before[0],
            previous_source=before[1].name.lower()))
    return tuple(found)


def reference_summary(log: ReplayLog, like: ReplaySummary, params: TractionParams,
                      settings: SummarySettings | None = None) -> dict[str, Any]:
    """The summary's numbers from the full tables (``like`` gives what tables do not hold)."""
    settings = settings or SummarySettings()
    state, cap = log.tables['traction_state'], log.tables['torque_cap']
    stamps = [row[1] for row in state.rows]
    gaps = [(later - earlier) * 1e-9 for earlier, later in itertools.pairwise(stamps)]
    median_s = statistics.median(gaps) if gaps else 0.0
    durations = [*gaps, median_s] if stamps else []
    margins = state.column('margin')
    status = [int(value) for value in state.column('status')]
    ok_rows = [index for index, value in enumerate(status) if value == Status.OK]
    min_margin = min((margins[index] for index in ok_rows), default=None)
    min_time = None
    if min_margin is not None:
        first = next(index for index in ok_rows if margins[index] == min_margin)
        min_time = log.time_s(stamps[first])
    slips = _drive_slips(log, driven_wheels(params))
    peak_slip = max((slips[index] for index in ok_rows), default=None)
    peak_time = None
    if peak_slip is not None:
        first = next(index for index in ok_rows if slips[index] == peak_slip)
        peak_time = log.time_s(stamps[first])
    mus = log.tables['friction_estimate'].column('friction_coefficient')
    prior = params.road.friction_coefficient
    ok = [value == Status.OK for value in status]
    members = {
        EventKind.OVER_LIMIT: [good and margin < 0.0 for good, margin in zip(ok, margins,
                                                                             strict=True)],
        EventKind.WHEELSPIN: [good and slip > settings.slip_threshold
                              for good, slip in zip(ok, slips, strict=True)],
        EventKind.FRICTION_DROP: [good and mu < (1.0 - settings.friction_drop_fraction) * prior
                                  for good, mu in zip(ok, mus, strict=True)],
    }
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
        slip_threshold=settings.slip_threshold, peak_slip=peak_slip, peak_slip_time_s=peak_time,
        slip_above_threshold_s=sum(duration for duration, member in zip(
            durations, members[EventKind.WHEELSPIN], strict=True) if member),
        min_friction_coefficient=min((mus[index] for index in ok_rows), default=None),
        friction_identifications=_reference_identifications(log, prior),
        events=_reference_events(log, members, slips, median_s),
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
    assert logged.as_dict() == reference_summary(log, logged, params)
    assert logged.truth_compared > 0
    assert (tmp_path / 'a.mcap').read_bytes() == (tmp_path / 'b.mcap').read_bytes()
    # Without an output bag (tract fleet without --out-dir): the same summary, the same log.
    bare_log = ReplayLog()
    bare = replay_offline(bag, params, None, log=bare_log)
    assert bare.output == ''
    assert bare.as_dict() == logged.as_dict() | {'output': ''}
    assert repr(bare_log.tables) == repr(log.tables)  # repr: NaN cells compare equal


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
    assert replay_offline(bag, params, None).as_dict() == logged.as_dict() | {'output': ''}
    assert logged.status_counts['stale'] and logged.status_counts['invalid']
    assert logged.time_over_limit_s > 0.0 and logged.cap_active_s > 0.0
    assert min(logged.event_counts().values()) > 0 and logged.friction_identifications
    assert logged.as_dict() == reference_summary(log, logged, params)


@pytest.mark.parametrize('threshold', [0.05, 1.0])
def test_reference_holds_for_another_slip_threshold(repo_root: Path, tmp_path: Path,
                                                    threshold: float) -> None:
    """The threshold is the summary's: wheelspin time and episodes follow it."""
    params = load_params(repo_root / 'bags' / 'gillespie_rwd_wet.yaml')
    settings = ReplaySettings(summary=SummarySettings(slip_threshold=threshold))
    log = ReplayLog()
    logged = replay_offline(repo_root / 'bags' / 'rwd_wet_open.mcap', params,
                            tmp_path / 'a.mcap', settings=settings, log=log)
    default = replay_offline(repo_root / 'bags' / 'rwd_wet_open.mcap', params,
                             tmp_path / 'b.mcap')
    assert logged.slip_threshold == threshold
    assert (logged.slip_above_threshold_s > default.slip_above_threshold_s) == (threshold < 0.2)
    assert logged.as_dict() == reference_summary(log, logged, params, settings.summary)


def _record(stamp_s: float, *, margin: float, status: Status = Status.OK,
            active: bool = False, slip: float = 0.0, gear: int = 1, mu: float = 0.8,
            source: FrictionSource = FrictionSource.PRIOR) -> OutputRecord:
    return OutputRecord(
        stamp_ns=round(stamp_s * 1e9), status=status, wheel_loads_n=(1.0, 2.0, 3.0, 4.0),
        drive_force_n=1.0, traction_limit_n=1.0, margin=margin, speed_mps=stamp_s,
        accel_mps2=0.0, friction_coefficient=mu, slip_ratio=(9.0, 9.0, slip, slip / 2),
        torque_cap_nm=1.0, cap_active=active, engine_torque_nm=0.0, gear=gear,
        friction_std=mu / 10, friction_lower_bound=0.0, friction_utilization=0.0,
        friction_source=source)


def _rear_drive() -> SummaryAccumulator:
    return SummaryAccumulator(compare_truth=False, driven_wheels=(False, False, True, True),
                              prior_friction_coefficient=0.8)


def test_episodes_by_hand() -> None:
    """Hand-made outputs: each kind's runs, cut by a STALE output, the last to the bag's end."""
    summary = _rear_drive()
    peak, bound = FrictionSource.PEAK, FrictionSource.LOWER_BOUND
    for record in (
            _record(0.0, margin=0.3),
            _record(0.1, margin=-0.2, slip=0.3, source=bound, mu=0.85),
            _record(0.2, margin=-0.4, slip=0.5, source=peak, mu=0.6),
            _record(0.3, margin=0.1, slip=0.25, source=peak, mu=0.5),
            _record(0.4, margin=-0.1, status=Status.STALE, slip=0.9, mu=0.5),
            _record(0.5, margin=-0.3, slip=-0.4, gear=-1, mu=0.5, source=peak),
            _record(0.6, margin=-0.2, slip=-0.1, gear=-1, mu=0.55)):
        summary.add_output(record)
    result = summary.summary(bag='b', output='o', namespace='', interrupted=False)
    # Front wheels (slip 9) are not driven; in reverse a negative slip is a spin.
    assert result.peak_slip == 0.5 and result.peak_slip_time_s == pytest.approx(0.2)
    assert result.min_friction_coefficient == 0.5
    brief = [(event.kind, round(event.start_s, 9), round(event.end_s, 9), event.outputs,
              event.gear, event.min_margin, event.peak_slip, event.friction_coefficient)
             for event in result.events]
    assert brief == [
        ('over_limit', 0.1, 0.3, 2, 1, -0.4, 0.5, 0.6),
        ('wheelspin', 0.1, 0.4, 3, 1, -0.4, 0.5, 0.5),
        ('friction_drop', 0.2, 0.4, 2, 1, -0.4, 0.5, 0.5),
        ('over_limit', 0.5, 0.7, 2, -1, -0.3, 0.4, 0.5),
        ('wheelspin', 0.5, 0.6, 1, -1, -0.3, 0.4, 0.5),
        ('friction_drop', 0.5, 0.7, 2, -1, -0.3, 0.4, 0.5),
    ]
    assert result.events[1].friction_std == pytest.approx(0.05)
    assert result.events[0].speed_mps == 0.1
    assert result.slip_above_threshold_s == pytest.approx(0.4)
    assert result.time_over_limit_s == pytest.approx(sum(
        event.duration_s for event in result.events if event.kind == 'over_limit'))
    assert result.friction_identifications == (
        FrictionIdentification(time_s=0.2, friction_coefficient=0.5, friction_std=0.05,
                               source='peak', previous_friction_coefficient=0.85,
                               previous_source='lower_bound'),
        FrictionIdentification(time_s=0.5, friction_coefficient=0.5, friction_std=0.05,
                               source='peak', previous_friction_coefficient=0.5,
                               previous_source='prior'))
    text = result.format_text()
    assert 'slip       driven wheels peak 0.500 at 0.20 s; above 0.2 for 0.40 s' in text
    assert 'events     2 over limit, 2 wheelspin, 2 friction drop' in text


@pytest.mark.parametrize(('options', 'named'), [
    ({'slip_threshold': 0.0}, 'slip threshold'),
    ({'slip_threshold': math.nan}, 'slip threshold'),
    ({'friction_drop_fraction': 1.0}, 'friction drop fraction'),
    ({'friction_drop_fraction': 0.0}, 'friction drop fraction')])
def test_summary_settings_are_checked(options: dict[str, float], named: str) -> None:
    """A threshold out of range is refused with its name."""
    with pytest.raises(ValueError, match=named):
        SummarySettings(**options)


def test_durations_weight_each_output_by_the_next_gap() -> None:
    """Hand-computed: gaps 0.1, 0.2, 0.1 s and the median gap for the last output."""
    summary = _rear_drive()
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
