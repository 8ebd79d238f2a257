"""What a replay saw and produced, as tables; the summary and the CSV files made from them.

Times in the tables: ``log_time_ns`` (bag receive time), ``stamp_ns`` (header stamp) and
``time_s``, the stamp in seconds since the first input's stamp. Durations in the summary weight
each output by the time to the next wheel-speed stamp (the last one by the median period).
"""

from __future__ import annotations

import bisect
import csv
import itertools
import math
import statistics
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tract_estimator.core.loads import WHEEL_NAMES
from tract_estimator.replay.conversions import InputMessage, header_stamp_ns, wheel_values
from tract_estimator.runtime import EstimatorOutput, InputName, Status

TRUTH_MATCH_TOLERANCE_NS = 10_000_000
"""Largest stamp difference at which a truth sample is compared with an output [ns]."""

_WHEEL_COLUMNS = {unit: tuple(f'{wheel}_{unit}' for wheel in WHEEL_NAMES)
                  for unit in ('radps', 'n')}
_SLIP_COLUMNS = tuple(f'slip_ratio_{wheel}' for wheel in WHEEL_NAMES)
_STATE_COLUMNS = ('drive_force_n', 'traction_limit_n', 'margin', 'speed_mps', 'accel_mps2',
                  'friction_coefficient', *_SLIP_COLUMNS, 'status')
_TIME_COLUMNS = ('log_time_ns', 'stamp_ns', 'time_s')

TABLE_COLUMNS: dict[str, tuple[str, ...]] = {
    'engine_torque': ('torque_nm',),
    'gear': ('gear',),
    'wheel_speeds': _WHEEL_COLUMNS['radps'],
    'wheel_loads': _WHEEL_COLUMNS['n'],
    'traction_state': _STATE_COLUMNS,
    'torque_cap': ('engine_torque_nm', 'gear', 'max_torque_nm', 'active'),
    'truth/wheel_loads': _WHEEL_COLUMNS['n'],
    'truth/traction_state': _STATE_COLUMNS,
}
"""Data columns of each table (after log_time_ns, stamp_ns, time_s), keyed by topic name."""


@dataclass(slots=True)
class Table:
    """Rows of one topic: ``(log_time_ns, stamp_ns, *values)``."""

    columns: tuple[str, ...]
    rows: list[tuple[float, ...]] = field(default_factory=list)

    def column(self, name: str) -> list[float]:
        """One data column's values."""
        index = self.columns.index(name) + 2
        return [row[index] for row in self.rows]


@dataclass(frozen=True, slots=True)
class WheelLoadError:
    """Estimated against true load of one wheel over the compared OK outputs.

    Attributes:
        wheel: Wheel name.
        rms_n: RMS of estimate - truth [N].
        max_n: Largest |estimate - truth| [N].
        rms_pct: ``rms_n`` in % of the wheel's mean true load.
        max_pct: ``max_n`` in % of the wheel's mean true load.
    """

    wheel: str
    rms_n: float
    max_n: float
    rms_pct: float
    max_pct: float


@dataclass(frozen=True, slots=True)
class ReplaySummary:
    """The numbers a replay prints and the golden tests compare.

    Attributes:
        bag: The input bag.
        output: The bag written.
        namespace: Namespace of the inputs and outputs ('' for the root).
        duration_s: Span of the log times read [s].
        input_messages: Messages read per input.
        copied_messages: Messages copied through (every input-bag message but replaced outputs).
        outputs: Output sets written (one per wheel-speed message).
        status_counts: Outputs per status name (ok, stale, invalid).
        min_margin: Smallest traction margin among OK outputs (None without any).
        min_margin_time_s: When it occurred [s since the first input stamp].
        time_over_limit_s: Time with OK outputs beyond the limit (margin < 0) [s].
        cap_active_s: Time the published cap was active [s].
        truth_compared: OK outputs compared with a truth load sample (0 without truth).
        load_errors: Per-wheel load error against truth; empty without truth topics.
        interrupted: Whether the replay was stopped before the end of the bag.
    """

    bag: str
    output: str
    namespace: str
    duration_s: float
    input_messages: dict[str, int]
    copied_messages: int
    outputs: int
    status_counts: dict[str, int]
    min_margin: float | None
    min_margin_time_s: float | None
    time_over_limit_s: float
    cap_active_s: float
    truth_compared: int
    load_errors: tuple[WheelLoadError, ...]
    interrupted: bool

    def as_dict(self) -> dict[str, Any]:
        """The summary as plain JSON-compatible data (infinities become strings)."""
        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return str(value)
            if isinstance(value, dict):
                return {key: clean(item) for key, item in value.items()}
            if isinstance(value, list | tuple):
                return [clean(item) for item in value]
            return value
        result: dict[str, Any] = clean(asdict(self))
        return result

    def format_text(self) -> str:
        """A few lines for a terminal."""
        counts = ', '.join(f'{count} {name}' for name, count in self.status_counts.items())
        inputs = ', '.join(f'{count} {name}' for name, count in self.input_messages.items())
        lines = [
            f'bag        {self.bag}' + ('  (interrupted)' if self.interrupted else ''),
            f'output     {self.output}',
            f'duration   {self.duration_s:.2f} s; inputs {inputs}; '
            f'{self.copied_messages} messages copied',
            f'outputs    {self.outputs} ({counts})',
        ]
        if self.min_margin is not None:
            lines.append(f'margin     min {self.min_margin:.3f} at {self.min_margin_time_s:.2f} s'
                         f'; over the limit {self.time_over_limit_s:.2f} s')
        lines.append(f'torque cap active {self.cap_active_s:.2f} s')
        if self.load_errors:
            lines.append(f'loads vs truth ({self.truth_compared} samples):')
            for error in self.load_errors:
                lines.append(f'  {error.wheel:<12} RMS {error.rms_n:7.1f} N '
                             f'({error.rms_pct:5.2f} %)  max {error.max_n:7.1f} N '
                             f'({error.max_pct:5.2f} %)')
        return '\n'.join(lines)


class ReplayLog:
    """Collects the inputs, outputs and truth of one replay."""

    def __init__(self) -> None:
        """Start with empty tables."""
        self.tables = {name: Table(columns) for name, columns in TABLE_COLUMNS.items()}
        self.first_stamp_ns: int | None = None
        self.first_log_ns: int | None = None
        self.last_log_ns: int | None = None
        self.copied_messages = 0

    def _seen(self, log_time_ns: int, stamp_ns: int) -> None:
        if self.first_stamp_ns is None:
            self.first_stamp_ns = stamp_ns
        if self.first_log_ns is None:
            self.first_log_ns = log_time_ns
        self.last_log_ns = log_time_ns

    def add_input(self, message: InputMessage) -> None:
        """Record an input message."""
        sample = message.sample
        self._seen(message.log_time_ns, sample.stamp_ns)
        values: tuple[float, ...]
        if message.name is InputName.ENGINE_TORQUE:
            values = (sample.torque_nm,)  # type: ignore[union-attr]
        elif message.name is InputName.GEAR:
            values = (sample.gear,)  # type: ignore[union-attr]
        else:
            values = sample.wheel_speeds_radps  # type: ignore[union-attr]
        self.tables[message.name.value].rows.append(
            (message.log_time_ns, sample.stamp_ns, *values))

    def add_output(self, log_time_ns: int, output: EstimatorOutput) -> None:
        """Record the outputs of one wheel-speed sample."""
        estimate, stamp = output.estimate, output.stamp_ns
        self.tables['wheel_loads'].rows.append((log_time_ns, stamp, *estimate.loads.as_tuple()))
        self.tables['traction_state'].rows.append((
            log_time_ns, stamp, estimate.drive_force_n, estimate.limit.force_n, estimate.margin,
            estimate.speed_mps, estimate.accel_mps2, output.friction_coefficient,
            *estimate.slip_ratio, int(output.status)))
        self.tables['torque_cap'].rows.append((log_time_ns, stamp, output.engine_torque_nm,
                                               output.gear, output.torque_cap_nm,
                                               int(output.cap_active)))

    def add_output_messages(self, log_time_ns: int, wheel_loads: Any, traction_state: Any,
                            torque_cap: Any, *, engine_torque_nm: float, gear: int) -> None:
        """Record one set of decoded output messages (a live node's), as :meth:`add_output`.

        The messages carry neither the torque nor the gear the estimate used: the caller gives
        the latest ones it sent.
        """
        stamp = header_stamp_ns(traction_state)
        self.tables['wheel_loads'].rows.append((log_time_ns, header_stamp_ns(wheel_loads),
                                                *wheel_values(wheel_loads)))
        self.tables['traction_state'].rows.append((
            log_time_ns, stamp, float(traction_state.drive_force_n),
            float(traction_state.traction_limit_n), float(traction_state.margin),
            float(traction_state.speed_mps), float(traction_state.accel_mps2),
            float(traction_state.friction_coefficient),
            *(float(slip) for slip in traction_state.slip_ratio), int(traction_state.status)))
        self.tables['torque_cap'].rows.append((log_time_ns, header_stamp_ns(torque_cap),
                                               engine_torque_nm, gear,
                                               float(torque_cap.max_torque_nm),
                                               int(torque_cap.active)))

    def add_truth(self, relative: str, log_time_ns: int, message: Any) -> None:
        """Record a decoded truth message (``truth/wheel_loads`` or ``truth/traction_state``)."""
        stamp = header_stamp_ns(message) or log_time_ns
        if relative == 'truth/wheel_loads':
            values: tuple[float, ...] = wheel_values(message)
        else:
            values = (float(message.drive_force_n), float(message.traction_limit_n),
                      float(message.margin), float(message.speed_mps),
                      float(message.accel_mps2), float(message.friction_coefficient),
                      *(float(slip) for slip in message.slip_ratio), int(message.status))
        self.tables[relative].rows.append((log_time_ns, stamp, *values))

    def time_s(self, stamp_ns: float) -> float:
        """Seconds since the first input stamp."""
        return (stamp_ns - (self.first_stamp_ns or 0)) * 1e-9

    def _durations_s(self, stamps: list[float]) -> list[float]:
        gaps = [(later - earlier) * 1e-9 for earlier, later in itertools.pairwise(stamps)]
        last = statistics.median(gaps) if gaps else 0.0
        return [*gaps, last] if stamps else []

    def _load_errors(self, ok_rows: list[int]) -> tuple[int, tuple[WheelLoadError, ...]]:
        truth = self.tables['truth/wheel_loads'].rows
        if not truth:
            return 0, ()
        truth = sorted(truth, key=lambda row: row[1])
        truth_stamps = [row[1] for row in truth]
        estimates = self.tables['wheel_loads'].rows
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

    def summary(self, *, bag: str, output: str, namespace: str,
                interrupted: bool) -> ReplaySummary:
        """Summarise what was recorded."""
        state = self.tables['traction_state']
        cap = self.tables['torque_cap']
        stamps = [row[1] for row in state.rows]
        durations = self._durations_s(stamps)
        margins = state.column('margin')
        status = [int(value) for value in state.column('status')]
        ok_rows = [index for index, value in enumerate(status) if value == Status.OK]
        min_margin = min((margins[index] for index in ok_rows), default=None)
        min_time = None
        if min_margin is not None:
            first = next(index for index in ok_rows if margins[index] == min_margin)
            min_time = self.time_s(stamps[first])
        over = sum(durations[index] for index in ok_rows if margins[index] < 0.0)
        active = sum(duration for duration, flag in zip(durations, cap.column('active'),
                                                        strict=True) if flag)
        compared, load_errors = self._load_errors(ok_rows)
        span = 0.0
        if self.first_log_ns is not None and self.last_log_ns is not None:
            span = (self.last_log_ns - self.first_log_ns) * 1e-9
        return ReplaySummary(
            bag=bag, output=output, namespace=namespace, duration_s=span,
            input_messages={name.value: len(self.tables[name.value].rows)
                            for name in InputName},
            copied_messages=self.copied_messages, outputs=len(state.rows),
            status_counts={member.name.lower(): status.count(member) for member in Status},
            min_margin=min_margin, min_margin_time_s=min_time, time_over_limit_s=over,
            cap_active_s=active, truth_compared=compared, load_errors=load_errors,
            interrupted=interrupted)

    def write_csv(self, directory: str | Path) -> list[Path]:
        """One CSV per non-empty table in ``directory`` (created); return the files written.

        Files are named after the topic (``truth/wheel_loads`` -> ``truth_wheel_loads.csv``);
        the header row names each column with its unit.
        """
        target = Path(directory)
        target.mkdir(parents=True, exist_ok=True)
        written = []
        for name, table in self.tables.items():
            if not table.rows:
                continue
            path = target / f'{name.replace("/", "_")}.csv'
            with path.open('w', newline='', encoding='utf-8') as stream:
                writer = csv.writer(stream)
                writer.writerow((*_TIME_COLUMNS, *table.columns))
                for row in table.rows:
                    writer.writerow((row[0], row[1], f'{self.time_s(row[1]):.6f}',
                                     *(repr(value) if isinstance(value, float) else value
                                       for value in row[2:])))
            written.append(path)
        return written
