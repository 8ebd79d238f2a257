"""The CAN bridge's ``/diagnostics`` report, in the style of diagnostic_updater.

One ``diagnostic_msgs/DiagnosticStatus`` named ``<node fully-qualified name>: CAN inputs`` per
report. Level, in order of precedence:

* ERROR: reading the bus failed, or handling a frame raised, since the last report;
* WARN: a mapped signal was not seen within ``can.signal_timeout_s`` (or never), or since the
  last report a mapped frame did not decode, a gear code was not in the map, or a value was a
  DBC value name (such as "invalid") instead of a number;
* OK.

Frames whose id is not in the DBC are counted but do not change the level: a vehicle bus
carries many frames a DBC does not describe. Ages are on the node clock, at receipt.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from tract_estimator.runtime import InputName

if TYPE_CHECKING:
    from collections.abc import Mapping

    from tract_estimator.can import DecodeCounts

_NS_PER_S = 1e9


def _age_text(age_s: float | None) -> str:
    return 'never' if age_s is None else f'{age_s:.2f} s'


@dataclass(frozen=True, slots=True)
class BridgeSnapshot:
    """The bridge's state at one report, copied under its lock.

    Attributes:
        counts: The decoder's counts (a copy).
        last_value_ns: Node-clock receipt time of each mapped signal's latest usable value.
        bus_errors: Failed reads of the bus so far.
        last_bus_error: The latest bus error, one line.
        callback_errors: Frames whose handling raised so far.
        published: Messages published per input so far.
    """

    counts: DecodeCounts
    last_value_ns: Mapping[str, int]
    bus_errors: int
    last_bus_error: str
    callback_errors: int
    published: Mapping[InputName, int]


@dataclass(slots=True)
class BridgeDiagnostics:
    """Builds the status from successive snapshots.

    Attributes:
        name: Status name, ``<node fully-qualified name>: CAN inputs``.
        hardware_id: hardware_id of the status, ``<interface>:<channel>``.
        signals: The mapped signals, ``FRAME.SIGNAL``.
        signal_timeout_s: Age beyond which a signal is stale [s].
        period_start_ns: Node-clock time the current period began [ns].
    """

    name: str
    hardware_id: str
    signals: tuple[str, ...]
    signal_timeout_s: float
    period_start_ns: int
    _previous: dict[str, int] = field(default_factory=dict)

    def report(self, snapshot: BridgeSnapshot, now_ns: int) -> DiagnosticStatus:
        """The status for the period ending at ``now_ns`` [ns]; starts a new period."""
        counts = snapshot.counts
        totals = {
            'frames': counts.frames,
            'decode_errors': counts.decode_errors,
            'gear_codes_skipped': counts.gear_codes_skipped.total(),
            'unavailable': counts.unavailable.total(),
            'bus_errors': snapshot.bus_errors,
            'callback_errors': snapshot.callback_errors,
        }
        since = {key: value - self._previous.get(key, 0) for key, value in totals.items()}
        elapsed_s = (now_ns - self.period_start_ns) / _NS_PER_S
        ages: dict[str, float | None] = {}
        for label in self.signals:
            seen = snapshot.last_value_ns.get(label)
            ages[label] = None if seen is None else (now_ns - seen) / _NS_PER_S
        stale = [label for label, age in ages.items()
                 if age is None or age > self.signal_timeout_s]
        errors: list[str] = []
        if since['bus_errors']:
            errors.append(f'{since["bus_errors"]} bus read error(s): {snapshot.last_bus_error}')
        if since['callback_errors']:
            errors.append(f'{since["callback_errors"]} frame(s) failed to publish')
        warnings: list[str] = []
        if stale:
            shown = ', '.join(f'{label} ({_age_text(ages[label])})' for label in stale)
            warnings.append(f'stale signals: {shown}')
        if since['decode_errors']:
            warnings.append(f'{since["decode_errors"]} decode error(s): '
                            f'{counts.last_decode_error}')
        if since['gear_codes_skipped']:
            codes = ', '.join(sorted(counts.gear_codes_skipped))
            warnings.append(f'{since["gear_codes_skipped"]} gear code(s) not in the map '
                            f'({codes})')
        if since['unavailable']:
            warnings.append(f'{since["unavailable"]} value(s) not a number (DBC value name)')
        if errors:
            level = DiagnosticStatus.ERROR
        elif warnings:
            level = DiagnosticStatus.WARN
        else:
            level = DiagnosticStatus.OK
        phrases = [*errors, *warnings] or [
            f'{since["frames"]} frames, every mapped signal within '
            f'{self.signal_timeout_s:g} s']
        rate = f'{since["frames"] / elapsed_s:.2f}' if elapsed_s > 0.0 else 'n/a'
        values = [
            KeyValue(key='frame rate [Hz]', value=rate),
            KeyValue(key='frames', value=str(counts.frames)),
            KeyValue(key='frames decoded', value=str(counts.decoded)),
            KeyValue(key='frames not used by the map', value=str(counts.not_mapped)),
            KeyValue(key='unknown frames', value=str(counts.unknown)),
            KeyValue(key='decode errors', value=str(counts.decode_errors)),
            KeyValue(key='last decode error', value=counts.last_decode_error),
            KeyValue(key='remote/error frames', value=str(counts.skipped_frames)),
            KeyValue(key='gear codes skipped', value=str(totals['gear_codes_skipped'])),
            KeyValue(key='values not a number', value=str(totals['unavailable'])),
            KeyValue(key='stale signals', value=str(len(stale))),
            *(KeyValue(key=f'{label} age [s]',
                       value='never' if age is None else f'{age:.3f}')
              for label, age in ages.items()),
            *(KeyValue(key=f'{name.value} published', value=str(snapshot.published[name]))
              for name in InputName),
            KeyValue(key='bus errors', value=str(snapshot.bus_errors)),
            KeyValue(key='last bus error', value=snapshot.last_bus_error),
            KeyValue(key='callback errors', value=str(snapshot.callback_errors)),
        ]
        self._previous = totals
        self.period_start_ns = now_ns
        return DiagnosticStatus(level=level, name=self.name, message='; '.join(phrases),
                                hardware_id=self.hardware_id, values=values)
