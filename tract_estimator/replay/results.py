"""What a replay's summary says, as data: :class:`ReplaySummary` and its parts.

:mod:`tract_estimator.replay.summary` computes it (and re-exports these names); this module
holds the result types and the summary's settings only. They stay plain Python: the running
totals are compiled with mypyc, while a :class:`ReplaySummary` keeps what Python gives it (a
total that nothing was added to is the integer ``0``, as ``tract replay --json`` and
``bags/*.expected.json`` show it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import Any

DEFAULT_SLIP_THRESHOLD = 0.2
"""Driven-wheel slip above which an output counts as wheelspin (just past the tires' peak)."""
DEFAULT_FRICTION_DROP_FRACTION = 0.1
"""A friction estimate this fraction below the prior counts as a friction drop."""
TEXT_EVENTS = 10
"""Events listed in the text summary; ``--json`` lists them all."""


@dataclass(frozen=True, slots=True)
class SummarySettings:
    """What the summary counts as wheelspin and as a friction drop.

    Attributes:
        slip_threshold: Driven-wheel slip above which an OK output is wheelspin [-], > 0.
        friction_drop_fraction: An OK output whose friction estimate is below
            ``(1 - friction_drop_fraction)`` times the prior is in a friction drop, in (0, 1).

    Raises:
        ValueError: A value out of its range (the message names it).
    """

    slip_threshold: float = DEFAULT_SLIP_THRESHOLD
    friction_drop_fraction: float = DEFAULT_FRICTION_DROP_FRACTION

    def __post_init__(self) -> None:
        """Check the ranges."""
        if not (math.isfinite(self.slip_threshold) and self.slip_threshold > 0.0):
            raise ValueError(f'slip threshold {self.slip_threshold!r}: must be a finite '
                             'number > 0')
        if not 0.0 < self.friction_drop_fraction < 1.0:
            raise ValueError(f'friction drop fraction {self.friction_drop_fraction!r}: must '
                             'be in (0, 1)')


class EventKind(StrEnum):
    """What an episode of a replay is."""

    OVER_LIMIT = 'over_limit'
    """OK outputs beyond the traction limit (margin < 0)."""
    WHEELSPIN = 'wheelspin'
    """OK outputs whose driven-wheel slip exceeds the slip threshold."""
    FRICTION_DROP = 'friction_drop'
    """OK outputs whose friction estimate is below the prior by the drop fraction."""


@dataclass(frozen=True, slots=True)
class ReplayEvent:
    """One episode: consecutive OK outputs over the limit, in wheelspin or in a friction drop.

    Attributes:
        kind: ``over_limit``, ``wheelspin`` or ``friction_drop`` (:class:`EventKind`).
        start_s: Stamp of its first output [s since the first input stamp].
        end_s: Stamp of the output after its last one; for an episode that lasts to the end
            of the bag, the last stamp plus the median period [s since the first input stamp].
        duration_s: ``end - start`` [s], from the integer stamps.
        outputs: Outputs in the episode.
        gear: Gear of its first output.
        speed_mps: Speed estimate at its first output [m/s].
        min_margin: Smallest traction margin during it [-].
        peak_slip: Largest driven-wheel slip during it [-].
        friction_coefficient: Lowest friction estimate during it [-].
        friction_std: 1-sigma of that estimate [-].
    """

    kind: str
    start_s: float
    end_s: float
    duration_s: float
    outputs: int
    gear: int
    speed_mps: float
    min_margin: float
    peak_slip: float
    friction_coefficient: float
    friction_std: float


@dataclass(frozen=True, slots=True)
class FrictionIdentification:
    """One identification of the road's friction: a stretch of outputs with source PEAK.

    Attributes:
        time_s: When the source became PEAK [s since the first input stamp].
        friction_coefficient: The estimate at the last output of the stretch: the value
            identified, which the estimate keeps afterwards until it relaxes [-].
        friction_std: Its 1-sigma [-].
        source: The source of that value: ``peak``.
        previous_friction_coefficient: The estimate just before the stretch [-] (the prior
            when the stretch starts the bag).
        previous_source: Its source: ``prior`` or ``lower_bound``.
    """

    time_s: float
    friction_coefficient: float
    friction_std: float
    source: str
    previous_friction_coefficient: float
    previous_source: str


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
        slip_threshold: The slip threshold of the wheelspin figures [-].
        peak_slip: Largest driven-wheel slip in the drive direction among OK outputs (None
            without any) [-].
        peak_slip_time_s: When it occurred [s since the first input stamp].
        slip_above_threshold_s: Time with OK outputs whose driven slip exceeds
            ``slip_threshold`` [s].
        min_friction_coefficient: Lowest friction estimate among OK outputs (None without
            any) [-].
        friction_identifications: Each stretch of outputs with friction source PEAK, in time
            order.
        events: Every episode over the limit, of wheelspin and of a friction drop, by start
            time (then in that order of kinds).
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
    slip_threshold: float
    peak_slip: float | None
    peak_slip_time_s: float | None
    slip_above_threshold_s: float
    min_friction_coefficient: float | None
    friction_identifications: tuple[FrictionIdentification, ...]
    events: tuple[ReplayEvent, ...]
    truth_compared: int
    load_errors: tuple[WheelLoadError, ...]
    interrupted: bool

    def event_counts(self) -> dict[str, int]:
        """Episodes per kind, every kind listed."""
        counts = dict.fromkeys((kind.value for kind in EventKind), 0)
        for event in self.events:
            counts[event.kind] += 1
        return counts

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
        if self.peak_slip is not None:
            lines.append(f'slip       driven wheels peak {self.peak_slip:.3f} at '
                         f'{self.peak_slip_time_s:.2f} s; above {self.slip_threshold:g} for '
                         f'{self.slip_above_threshold_s:.2f} s')
        if self.min_friction_coefficient is not None:
            found = ', '.join(f'{item.friction_coefficient:.3f} at {item.time_s:.2f} s'
                              for item in self.friction_identifications[:TEXT_EVENTS])
            more = len(self.friction_identifications) - TEXT_EVENTS
            lines.append(f'friction   lowest estimate {self.min_friction_coefficient:.3f}; '
                         f'{len(self.friction_identifications)} identified (source peak)'
                         + (f': {found}' if found else '')
                         + (f', {more} more' if more > 0 else ''))
        lines.append('events     ' + ', '.join(f'{count} {kind.replace("_", " ")}'
                                               for kind, count in self.event_counts().items()))
        for event in self.events[:TEXT_EVENTS]:
            lines.append(f'  {event.kind:<13} {event.start_s:6.2f} .. {event.end_s:6.2f} s '
                         f'gear {event.gear:2d} {event.speed_mps:6.2f} m/s  margin min '
                         f'{event.min_margin:7.3f}  slip peak {event.peak_slip:6.3f}  mu '
                         f'{event.friction_coefficient:.3f}')
        if len(self.events) > TEXT_EVENTS:
            lines.append(f'  ... {len(self.events) - TEXT_EVENTS} more (--json lists them all)')
        if self.load_errors:
            lines.append(f'loads vs truth ({self.truth_compared} samples):')
            for error in self.load_errors:
                lines.append(f'  {error.wheel:<12} RMS {error.rms_n:7.1f} N '
                             f'({error.rms_pct:5.2f} %)  max {error.max_n:7.1f} N '
                             f'({error.max_pct:5.2f} %)')
        return '\n'.join(lines)

