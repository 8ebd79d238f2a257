"""The summary of a replay: counts, margins, time over the limit, load error against truth.

Durations weight each output by the time to the next wheel-speed stamp (the last one by the
median period). Times are seconds since the first input's stamp.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tract_estimator.messages.outputs import WHEEL_NAMES
from tract_estimator.replay.conversions import InputMessage
from tract_estimator.runtime import InputName, OutputRecord, Status

TRUTH_MATCH_TOLERANCE_NS = 10_000_000
"""Largest stamp difference at which a truth sample is compared with an output [ns]."""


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
    """The numbers a replay prints and the change-detection test compares.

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


class SummaryAccumulator:
    """The numbers of a :class:`ReplaySummary`, kept as running totals while replaying.

    Every replay (offline, live) and ``tract fleet`` summarise through this one class. Memory
    grows by 4 bytes per output (the stamp gaps, for the median period that weights the last
    output) and, only with ``compare_truth``, by the stamps and loads of the truth and of the
    OK outputs (80 bytes per pair) for the nearest-stamp comparison; not by whole rows of
    Python objects.
    """

    def __init__(self, *, compare_truth: bool) -> None:
        """Start with nothing seen; keep OK outputs' loads only to ``compare_truth``."""
        self.copied_messages = 0
        self._compare_truth = compare_truth
        self._inputs = dict.fromkeys(InputName, 0)
        self._first_stamp_ns: int | None = None
        self._first_log_ns: int | None = None
        self._last_log_ns: int | None = None
        self._status_counts = dict.fromkeys(Status, 0)
        self._outputs = 0
        self._previous: tuple[int, bool, bool] | None = None
        """Stamp of the previous output, whether it was OK beyond the limit, cap active."""
        self._gaps_ns = array('i')
        """Stamp gaps [ns]; 32 bits while they fit (4 bytes per output at any usual rate)."""
        self._over_s: float = 0
        self._active_s: float = 0
        self._min_margin: float | None = None
        self._min_margin_stamp_ns = 0
        self._truth_stamps = array('q')
        self._truth_loads = array('d')
        self._ok_stamps = array('q')
        self._ok_loads = array('d')

    def add_input(self, message: InputMessage) -> None:
        """Count an input message."""
        if self._first_stamp_ns is None:
            self._first_stamp_ns = message.sample.stamp_ns
        if self._first_log_ns is None:
            self._first_log_ns = message.log_time_ns
        self._last_log_ns = message.log_time_ns
        self._inputs[message.name] += 1

    def add_output(self, record: OutputRecord) -> None:
        """Take one output into the totals."""
        stamp = record.stamp_ns
        if self._previous is not None:
            earlier, over, active = self._previous
            try:
                self._gaps_ns.append(stamp - earlier)
            except OverflowError:  # a gap beyond +-2.1 s: widen to 64 bits, once
                self._gaps_ns = array('q', self._gaps_ns)
                self._gaps_ns.append(stamp - earlier)
            self._weigh((stamp - earlier) * 1e-9, over, active)
        self._outputs += 1
        self._status_counts[record.status] += 1
        margin = record.margin
        ok = record.status == Status.OK
        if ok:
            if self._min_margin is None or margin < self._min_margin:
                self._min_margin, self._min_margin_stamp_ns = margin, stamp
            if self._compare_truth:
                self._ok_stamps.append(stamp)
                self._ok_loads.extend(record.wheel_loads_n)
        self._previous = (stamp, ok and margin < 0.0, record.cap_active)

    def _weigh(self, duration_s: float, over: bool, active: bool) -> None:
        if over:
            self._over_s += duration_s
        if active:
            self._active_s += duration_s

    def add_truth_loads(self, stamp_ns: int, loads_n: tuple[float, float, float, float]) -> None:
        """Keep a ``truth/wheel_loads`` sample for the comparison."""
        self._truth_stamps.append(stamp_ns)
        self._truth_loads.extend(loads_n)

    def _load_errors(self) -> tuple[int, tuple[WheelLoadError, ...]]:
        """Nearest truth sample within the tolerance per OK output."""
        if not self._truth_stamps or not self._ok_stamps:
            return 0, ()
        order = np.argsort(np.frombuffer(self._truth_stamps, dtype=np.int64), kind='stable')
        truth_stamps = np.frombuffer(self._truth_stamps, dtype=np.int64)[order]
        truth_loads = np.frombuffer(self._truth_loads).reshape(-1, 4)[order]
        stamps = np.frombuffer(self._ok_stamps, dtype=np.int64)
        position = np.searchsorted(truth_stamps, stamps, side='left')
        count = truth_stamps.size
        left = np.clip(position - 1, 0, count - 1)
        right = np.clip(position, 0, count - 1)
        left_gap = np.abs(truth_stamps[left] - stamps)
        right_gap = np.abs(truth_stamps[right] - stamps)
        use_left = (position >= 1) & (left_gap <= TRUTH_MATCH_TOLERANCE_NS)
        use_right = (position < count) & (right_gap <= TRUTH_MATCH_TOLERANCE_NS) & (
            ~use_left | (right_gap < left_gap))
        matched = use_left | use_right
        if not matched.any():
            return 0, ()
        best = np.where(use_right, right, left)[matched]
        estimates = np.frombuffer(self._ok_loads).reshape(-1, 4)[matched]
        truths = truth_loads[best]
        errors = []
        pairs = int(matched.sum())
        for wheel_index, wheel in enumerate(WHEEL_NAMES):
            diffs = estimates[:, wheel_index] - truths[:, wheel_index]
            mean_true = math.fsum(truths[:, wheel_index].tolist()) / pairs
            rms = math.sqrt(math.fsum((diffs * diffs).tolist()) / pairs)
            largest = float(np.max(np.abs(diffs)))
            scale = 100.0 / mean_true if mean_true > 0.0 else math.nan
            errors.append(WheelLoadError(wheel=wheel, rms_n=rms, max_n=largest,
                                         rms_pct=rms * scale, max_pct=largest * scale))
        return pairs, tuple(errors)

    def summary(self, *, bag: str, output: str, namespace: str,
                interrupted: bool) -> ReplaySummary:
        """The summary of everything taken in."""
        over, active = self._over_s, self._active_s
        if self._previous is not None:
            last = 0.0
            if self._gaps_ns:
                ordered = np.frombuffer(self._gaps_ns, dtype=np.dtype(
                    f'i{self._gaps_ns.itemsize}'))
                ordered.sort()  # in place: no second copy of the gaps at the peak
                middle = ordered.size // 2
                if ordered.size % 2:
                    last = int(ordered[middle]) * 1e-9
                else:
                    last = (int(ordered[middle - 1]) * 1e-9 + int(ordered[middle]) * 1e-9) / 2
            _, last_over, last_active = self._previous
            if last_over:
                over += last
            if last_active:
                active += last
        min_time = None
        if self._min_margin is not None:
            min_time = (self._min_margin_stamp_ns - (self._first_stamp_ns or 0)) * 1e-9
        compared, load_errors = self._load_errors()
        span = 0.0
        if self._first_log_ns is not None and self._last_log_ns is not None:
            span = (self._last_log_ns - self._first_log_ns) * 1e-9
        return ReplaySummary(
            bag=bag, output=output, namespace=namespace, duration_s=span,
            input_messages={name.value: count for name, count in self._inputs.items()},
            copied_messages=self.copied_messages, outputs=self._outputs,
            status_counts={member.name.lower(): count
                           for member, count in self._status_counts.items()},
            min_margin=self._min_margin, min_margin_time_s=min_time, time_over_limit_s=over,
            cap_active_s=active, truth_compared=compared, load_errors=load_errors,
            interrupted=interrupted)
