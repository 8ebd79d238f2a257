"""The summary of a replay: counts, margins, slip, friction, events, load error against truth.

Durations weight each output by the time to the next wheel-speed stamp (the last one by the
median period). Times are seconds since the first input's stamp.

Slip is the driven wheels' slip in the drive direction
(:func:`tract_estimator.core.slip.drive_slip`: the worst driven wheel, positive when it spins
in the engaged gear's direction). Episodes (:class:`ReplayEvent`) are runs of consecutive OK
outputs that are beyond the limit (margin < 0), whose slip exceeds
:attr:`SummarySettings.slip_threshold` (wheelspin), or whose friction estimate is below the
prior (``road.friction_coefficient``) by more than :attr:`SummarySettings.friction_drop_fraction`
(a friction drop). Each lasts from its first output's stamp to the next output's stamp (the
last output of the bag weighs the median period), so an episode's duration is the time its
outputs count for in :attr:`ReplaySummary.time_over_limit_s` or
:attr:`ReplaySummary.slip_above_threshold_s`.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

from tract_estimator.compiled import register_pickling
from tract_estimator.core.friction import FrictionSource
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import TractionParams
from tract_estimator.core.slip import drive_slip
from tract_estimator.messages.outputs import WHEEL_NAMES
from tract_estimator.replay.conversions import InputMessage
from tract_estimator.replay.results import (
    DEFAULT_FRICTION_DROP_FRACTION,
    DEFAULT_SLIP_THRESHOLD,
    TEXT_EVENTS,
    EventKind,
    FrictionIdentification,
    ReplayEvent,
    ReplaySummary,
    SummarySettings,
    WheelLoadError,
)
from tract_estimator.runtime import InputName, OutputRecord, Status

__all__ = [
    'DEFAULT_FRICTION_DROP_FRACTION',
    'DEFAULT_SLIP_THRESHOLD',
    'TEXT_EVENTS',
    'TRUTH_MATCH_TOLERANCE_NS',
    'EventKind',
    'FrictionIdentification',
    'ReplayEvent',
    'ReplaySummary',
    'SummaryAccumulator',
    'SummarySettings',
    'WheelLoadError',
]

TRUTH_MATCH_TOLERANCE_NS = 10_000_000
"""Largest stamp difference at which a truth sample is compared with an output [ns]."""


_KIND_ORDER = {kind: index for index, kind in enumerate(EventKind)}
# Enum members as constants of the compiled module (the members are attributes of classes of
# plain Python, looked up at each use otherwise).
_OVER_LIMIT: Final = EventKind.OVER_LIMIT
_WHEELSPIN: Final = EventKind.WHEELSPIN
_FRICTION_DROP: Final = EventKind.FRICTION_DROP
_OK: Final = Status.OK
_STALE: Final = Status.STALE
_INVALID: Final = Status.INVALID
_PEAK: Final = FrictionSource.PEAK
_ENGINE_TORQUE: Final = InputName.ENGINE_TORQUE
_GEAR: Final = InputName.GEAR
_WHEEL_SPEEDS: Final = InputName.WHEEL_SPEEDS

_BLOCK: Final = 1024
"""Numbers a :class:`_Column` holds as objects before it stores them."""


class _Column:
    """Numbers stored as C values in an ``array``, taken in a block at a time.

    One ``array.fromlist`` per block instead of one ``array`` method call per number (a
    generic call from compiled code); at most a block of numbers is held as objects. ``wider``: the
    type code to widen the array to when a number does not fit its own ('' to raise
    OverflowError); the numbers stay the same.
    """

    __slots__ = ('_pending', '_values', '_wider')

    def __init__(self, typecode: str, *, wider: str = '') -> None:
        self._values: array[Any] = array(typecode)
        self._wider = wider
        self._pending: list[object] = []

    def add(self, value: object) -> None:
        """Take one number."""
        pending = self._pending
        pending.append(value)
        if len(pending) >= _BLOCK:
            self._store()

    def add_all(self, values: Sequence[object]) -> None:
        """Take several numbers, in order."""
        pending = self._pending
        pending.extend(values)
        if len(pending) >= _BLOCK:
            self._store()

    def _store(self) -> None:
        # fromlist: one resize, and nothing taken when a number does not fit.
        try:
            self._values.fromlist(self._pending)
        except OverflowError:
            if not self._wider:
                raise
            self._values = array(self._wider, self._values)
            self._wider = ''
            self._values.fromlist(self._pending)
        self._pending.clear()

    def values(self) -> array[Any]:
        """Every number taken, in order."""
        if self._pending:
            self._store()
        return self._values


class _Episode:
    """An episode still open: its first output and the extremes so far."""

    __slots__ = ('friction_coefficient', 'friction_std', 'gear', 'min_margin', 'outputs',
                 'peak_slip', 'speed_mps', 'start_ns')

    def __init__(self, record: OutputRecord, slip: float) -> None:
        self.start_ns = record.stamp_ns
        self.gear = record.gear
        self.speed_mps = record.speed_mps
        self.outputs = 1
        self.min_margin = record.margin
        self.peak_slip = slip
        self.friction_coefficient = record.friction_coefficient
        self.friction_std = record.friction_std

    def take(self, record: OutputRecord, slip: float) -> None:
        self.outputs += 1
        self.min_margin = min(self.min_margin, record.margin)
        self.peak_slip = max(self.peak_slip, slip)
        if record.friction_coefficient < self.friction_coefficient:
            self.friction_coefficient = record.friction_coefficient
            self.friction_std = record.friction_std


@dataclass(slots=True)
class _Identification:
    """A stretch of PEAK outputs still open."""

    start_ns: int
    coefficient: float
    std: float
    previous_coefficient: float
    previous_source: FrictionSource


@dataclass(slots=True)
class _Closed:
    """Episodes and identifications that have ended, with stamps still in nanoseconds."""

    events: list[tuple[EventKind, _Episode, int | None]] = field(default_factory=list)
    """Kind, episode and the stamp of the output after it (None: open at the end)."""
    identifications: list[_Identification] = field(default_factory=list)


class SummaryAccumulator:
    """The numbers of a :class:`ReplaySummary`, kept as running totals while replaying.

    Every replay (offline, live) and ``tract fleet`` summarise through this one class. Memory
    grows by 4 bytes per output (the stamp gaps, for the median period that weights the last
    output), by one small record per episode and friction identification, and, only with
    ``compare_truth``, by the stamps and loads of the truth and of the OK outputs (80 bytes per
    pair) for the nearest-stamp comparison; not by whole rows of Python objects.

    Args:
        compare_truth: Keep the OK outputs' loads for the comparison with truth loads.
        driven_wheels: Which wheels the engine drives, front_left .. rear_right (the slip
            figures take the worst of these).
        prior_friction_coefficient: The friction the estimator starts from
            (``road.friction_coefficient``), the reference of a friction drop [-].
        settings: Slip threshold and friction-drop fraction.
    """

    def __init__(self, *, compare_truth: bool, driven_wheels: tuple[bool, bool, bool, bool],
                 prior_friction_coefficient: float,
                 settings: SummarySettings | None = None) -> None:
        """Start with nothing seen; keep OK outputs' loads only to ``compare_truth``."""
        self.copied_messages = 0
        self.settings = settings or SummarySettings()
        self._slip_threshold = self.settings.slip_threshold
        self._compare_truth = compare_truth
        self._driven: Sequence[bool] = driven_wheels
        """Made a Python tuple once here (the compiled 4-tuple passed as a sequence would be made
        one per call)."""
        self._prior = prior_friction_coefficient
        self._drop_below = (1.0 - self.settings.friction_drop_fraction) * (
            prior_friction_coefficient)
        self._torque_inputs = self._gear_inputs = self._wheel_speed_inputs = 0
        """Input messages counted, per input (attributes: counted in C integers)."""
        self._first_stamp_ns = self._first_log_ns = self._last_log_ns = 0
        """The first input's stamp and log time, the last one's log time (with any input)."""
        self._ok_outputs = self._stale_outputs = self._invalid_outputs = 0
        """Outputs counted, per status."""
        self._outputs = 0
        self._previous_stamp_ns = 0
        """Stamp of the previous output (with ``_outputs`` > 0)."""
        self._previous_over = self._previous_active = self._previous_spinning = False
        """Whether the previous output was OK beyond the limit, had the cap active, was OK
        with slip above the threshold."""
        self._gaps_ns = _Column('i', wider='q')
        """Stamp gaps [ns]; 32 bits while they fit (4 bytes per output at any usual rate)."""
        # The integer 0 until a duration is added, as the interpreter leaves it (compiled, a
        # plain float would start as 0.0): a bag never over the limit reports 0, as
        # bags/*.expected.json and `tract replay --json` show.
        self._over_s: float | int = 0
        self._active_s: float | int = 0
        self._slip_s: float | int = 0
        self._min_margin: float | None = None
        self._min_margin_stamp_ns = 0
        self._peak_slip: float | None = None
        self._peak_slip_stamp_ns = 0
        self._min_friction: float | None = None
        self._open: dict[EventKind, _Episode] = {}
        self._closed = _Closed()
        self._identification: _Identification | None = None
        self._friction = prior_friction_coefficient
        self._friction_source = FrictionSource.PRIOR
        """The previous output's friction estimate and source."""
        self._truth_stamps = _Column('q')
        self._truth_loads = _Column('d')
        self._ok_stamps = _Column('q')
        self._ok_loads = _Column('d')

    @classmethod
    def for_params(cls, params: TractionParams, *, compare_truth: bool,
                   settings: SummarySettings | None = None) -> SummaryAccumulator:
        """An accumulator for a replay of the vehicle ``params`` describes."""
        return cls(compare_truth=compare_truth,
                   driven_wheels=VehicleModel.from_params(params).driven_wheels,
                   prior_friction_coefficient=params.road.friction_coefficient,
                   settings=settings)

    def add_input(self, message: InputMessage) -> None:
        """Count an input message."""
        name = message.name
        if not (self._torque_inputs or self._gear_inputs or self._wheel_speed_inputs):
            self._first_stamp_ns = message.sample.stamp_ns
            self._first_log_ns = message.log_time_ns
        self._last_log_ns = message.log_time_ns
        if name is _WHEEL_SPEEDS:
            self._wheel_speed_inputs += 1
        elif name is _ENGINE_TORQUE:
            self._torque_inputs += 1
        elif name is _GEAR:
            self._gear_inputs += 1
        else:
            raise ValueError(f'{name!r} is not an input')

    def _input_messages(self, name: InputName) -> int:
        """Input messages of ``name`` counted."""
        if name is _WHEEL_SPEEDS:
            return self._wheel_speed_inputs
        return self._torque_inputs if name is _ENGINE_TORQUE else self._gear_inputs

    def add_output(self, record: OutputRecord) -> None:
        """Take one output into the totals."""
        stamp = record.stamp_ns
        if self._outputs:
            earlier = self._previous_stamp_ns
            self._gaps_ns.add(stamp - earlier)
            self._weigh((stamp - earlier) * 1e-9, self._previous_over, self._previous_active,
                        self._previous_spinning)
        self._outputs += 1
        status = record.status
        ok = status == _OK
        if ok:
            self._ok_outputs += 1
        elif status == _STALE:
            self._stale_outputs += 1
        elif status == _INVALID:
            self._invalid_outputs += 1
        else:
            raise ValueError(f'{status!r} is not a status')
        margin = record.margin
        spinning = False
        if ok:
            if self._min_margin is None or margin < self._min_margin:
                self._min_margin, self._min_margin_stamp_ns = margin, stamp
            slip = drive_slip(record.slip_ratio, self._driven, record.gear)
            if self._peak_slip is None or slip > self._peak_slip:
                self._peak_slip, self._peak_slip_stamp_ns = slip, stamp
            spinning = slip > self._slip_threshold
            friction = record.friction_coefficient
            if self._min_friction is None or friction < self._min_friction:
                self._min_friction = friction
            self._episode(_OVER_LIMIT, margin < 0.0, record, slip)
            self._episode(_WHEELSPIN, spinning, record, slip)
            self._episode(_FRICTION_DROP, friction < self._drop_below, record, slip)
            if self._compare_truth:
                self._ok_stamps.add(stamp)
                self._ok_loads.add_all(record.wheel_loads_n)
        else:
            for kind in tuple(self._open):
                self._closed.events.append((kind, self._open.pop(kind), stamp))
        self._identify(record)
        self._previous_stamp_ns = stamp
        self._previous_over = ok and margin < 0.0
        self._previous_active = record.cap_active
        self._previous_spinning = spinning

    def _episode(self, kind: EventKind, inside: bool, record: OutputRecord,
                 slip: float) -> None:
        episode = self._open.get(kind)
        if inside:
            if episode is None:
                self._open[kind] = _Episode(record, slip)
            else:
                episode.take(record, slip)
        elif episode is not None:
            self._closed.events.append((kind, self._open.pop(kind), record.stamp_ns))

    def _identify(self, record: OutputRecord) -> None:
        source = record.friction_source
        current = self._identification
        if source is _PEAK:
            if current is None:
                current = self._identification = _Identification(
                    start_ns=record.stamp_ns, coefficient=0.0, std=0.0,
                    previous_coefficient=self._friction,
                    previous_source=self._friction_source)
            current.coefficient, current.std = (record.friction_coefficient,
                                                record.friction_std)
        elif current is not None:
            self._closed.identifications.append(current)
            self._identification = None
        self._friction = record.friction_coefficient
        self._friction_source = source

    def _weigh(self, duration_s: float, over: bool, active: bool, spinning: bool) -> None:
        if over:
            self._over_s += duration_s
        if active:
            self._active_s += duration_s
        if spinning:
            self._slip_s += duration_s

    def add_truth_loads(self, stamp_ns: int, loads_n: Sequence[float]) -> None:
        """Keep a ``truth/wheel_loads`` sample for the comparison: its four loads [N]."""
        if len(loads_n) != len(WHEEL_NAMES):
            raise ValueError(f'{len(loads_n)} truth loads for {len(WHEEL_NAMES)} wheels')
        self._truth_stamps.add(stamp_ns)
        self._truth_loads.add_all(loads_n)

    def _load_errors(self) -> tuple[int, tuple[WheelLoadError, ...]]:
        """Nearest truth sample within the tolerance per OK output."""
        truth_stamps_ns, ok_stamps_ns = self._truth_stamps.values(), self._ok_stamps.values()
        if not truth_stamps_ns or not ok_stamps_ns:
            return 0, ()
        order = np.argsort(np.frombuffer(truth_stamps_ns, dtype=np.int64), kind='stable')
        truth_stamps = np.frombuffer(truth_stamps_ns, dtype=np.int64)[order]
        truth_loads = np.frombuffer(self._truth_loads.values()).reshape(-1, 4)[order]
        stamps = np.frombuffer(ok_stamps_ns, dtype=np.int64)
        position = np.searchsorted(truth_stamps, stamps, side='left')
        count = truth_stamps.size
        # 0 <= position <= count: the neighbours' indices, clipped to the truth samples
        # (np.maximum and np.minimum: np.clip's dispatch costs more than the rest here).
        left = np.maximum(position - 1, 0)
        right = np.minimum(position, count - 1)
        left_gap = np.abs(truth_stamps[left] - stamps)
        right_gap = np.abs(truth_stamps[right] - stamps)
        use_left = (position >= 1) & (left_gap <= TRUTH_MATCH_TOLERANCE_NS)
        use_right = (position < count) & (right_gap <= TRUTH_MATCH_TOLERANCE_NS) & (
            ~use_left | (right_gap < left_gap))
        matched = use_left | use_right
        if not matched.any():
            return 0, ()
        best = np.where(use_right, right, left)[matched]
        # Wheel by wheel in rows (contiguous: fsum reads them through a memoryview, without
        # a list of them).
        estimates = np.ascontiguousarray(
            np.frombuffer(self._ok_loads.values()).reshape(-1, 4)[matched].T)
        truths = np.ascontiguousarray(truth_loads[best].T)
        errors = []
        pairs = int(matched.sum())
        for wheel_index, wheel in enumerate(WHEEL_NAMES):
            diffs = estimates[wheel_index] - truths[wheel_index]
            mean_true = math.fsum(memoryview(truths[wheel_index])) / pairs
            rms = math.sqrt(math.fsum(memoryview(diffs * diffs)) / pairs)
            largest = float(np.max(np.abs(diffs)))
            scale = 100.0 / mean_true if mean_true > 0.0 else math.nan
            errors.append(WheelLoadError(wheel=wheel, rms_n=rms, max_n=largest,
                                         rms_pct=rms * scale, max_pct=largest * scale))
        return pairs, tuple(errors)

    def _median_gap_s(self) -> float:
        """The median stamp gap [s]: the weight of the last output (0 with one output)."""
        gaps = self._gaps_ns.values()
        if not gaps:
            return 0.0
        ordered = np.frombuffer(gaps, dtype=np.dtype(f'i{gaps.itemsize}'))
        ordered.sort()  # in place: no second copy of the gaps at the peak
        middle = ordered.size // 2
        if ordered.size % 2:
            return int(ordered[middle]) * 1e-9
        return (int(ordered[middle - 1]) * 1e-9 + int(ordered[middle]) * 1e-9) / 2

    def _events(self, last_s: float) -> tuple[ReplayEvent, ...]:
        first = self._first_stamp_ns
        last_stamp = self._previous_stamp_ns if self._outputs else first
        pending = [*self._closed.events, *((kind, episode, None)
                                           for kind, episode in self._open.items())]
        pending.sort(key=lambda item: (item[1].start_ns, _KIND_ORDER[item[0]]))
        events = []
        for kind, episode, end_ns in pending:
            if end_ns is None:
                duration = (last_stamp - episode.start_ns) * 1e-9 + last_s
            else:
                duration = (end_ns - episode.start_ns) * 1e-9
            start = (episode.start_ns - first) * 1e-9
            end = ((end_ns - first) * 1e-9 if end_ns is not None
                   else (last_stamp - first) * 1e-9 + last_s)
            events.append(ReplayEvent(
                kind=kind.value, start_s=start, end_s=end, duration_s=duration,
                outputs=episode.outputs, gear=episode.gear, speed_mps=episode.speed_mps,
                min_margin=episode.min_margin, peak_slip=episode.peak_slip,
                friction_coefficient=episode.friction_coefficient,
                friction_std=episode.friction_std))
        return tuple(events)

    def _identifications(self) -> tuple[FrictionIdentification, ...]:
        first = self._first_stamp_ns
        found = [*self._closed.identifications]
        if self._identification is not None:
            found.append(self._identification)
        return tuple(FrictionIdentification(
            time_s=(item.start_ns - first) * 1e-9, friction_coefficient=item.coefficient,
            friction_std=item.std, source=FrictionSource.PEAK.name.lower(),
            previous_friction_coefficient=item.previous_coefficient,
            previous_source=item.previous_source.name.lower()) for item in found)

    def summary(self, *, bag: str, output: str, namespace: str,
                interrupted: bool) -> ReplaySummary:
        """The summary of everything taken in."""
        over, active, spinning = self._over_s, self._active_s, self._slip_s
        last = self._median_gap_s()
        if self._outputs:
            if self._previous_over:
                over += last
            if self._previous_active:
                active += last
            if self._previous_spinning:
                spinning += last
        first = self._first_stamp_ns
        min_time = None
        if self._min_margin is not None:
            min_time = (self._min_margin_stamp_ns - first) * 1e-9
        slip_time = None
        if self._peak_slip is not None:
            slip_time = (self._peak_slip_stamp_ns - first) * 1e-9
        compared, load_errors = self._load_errors()
        span = 0.0
        if self._torque_inputs or self._gear_inputs or self._wheel_speed_inputs:
            span = (self._last_log_ns - self._first_log_ns) * 1e-9
        return ReplaySummary(
            bag=bag, output=output, namespace=namespace, duration_s=span,
            input_messages={name.value: self._input_messages(name) for name in InputName},
            copied_messages=self.copied_messages, outputs=self._outputs,
            status_counts={member.name.lower(): count
                           for member, count in ((_OK, self._ok_outputs),
                                                 (_STALE, self._stale_outputs),
                                                 (_INVALID, self._invalid_outputs))},
            min_margin=self._min_margin, min_margin_time_s=min_time, time_over_limit_s=over,
            cap_active_s=active, slip_threshold=self.settings.slip_threshold,
            peak_slip=self._peak_slip, peak_slip_time_s=slip_time,
            slip_above_threshold_s=spinning, min_friction_coefficient=self._min_friction,
            friction_identifications=self._identifications(), events=self._events(last),
            truth_compared=compared, load_errors=load_errors, interrupted=interrupted)

register_pickling(globals())
