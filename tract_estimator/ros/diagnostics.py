"""Periodic ``/diagnostics`` report of the node, in the style of diagnostic_updater.

One ``diagnostic_msgs/DiagnosticStatus`` named ``<node fully-qualified name>: traction`` per
report. Level, in order of precedence:

* ERROR: a callback raised an unexpected exception since the last report;
* STALE: no output published yet, or no wheel speeds received during the last period;
* WARN: the latest output is STALE or INVALID, an input was rejected since the last report,
  a negative traction margin (beyond the limit) was seen since the last report, or time went
  back since the last report (the node clock, or the wheel-speed stamps: a ``/clock`` reset, a
  bag played with ``--loop``);
* OK.

The endpoints of other nodes that cannot match one of the node's (type or QoS:
:mod:`tract_estimator.ros.topic_watch`) are listed under ``incompatible endpoints``; they leave
the level alone (they are about other nodes, not the estimate: a supervisor that derates on
WARN should not derate for a misconfigured ``ros2 topic echo``).

Rates and ages are measured on the node clock (sim time when ``use_sim_time``) at receipt;
the estimator's own timeouts use the messages' stamps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from tract_estimator.ros.raw_path import InputActivity, OutputActivity
from tract_estimator.runtime import InputName, Status

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from tract_estimator.runtime import EstimatorOutput, InputStats
    from tract_estimator.runtime.timing import StampClock

_NS_PER_S = 1e9


@dataclass(slots=True)
class TractionDiagnostics:
    """What happened between two reports, and the DiagnosticStatus that summarises it.

    Attributes:
        name: Status name, ``<node fully-qualified name>: traction``.
        hardware_id: hardware_id of the status.
        period_start_ns: Node-clock time the current period began [ns].
    """

    name: str
    hardware_id: str
    period_start_ns: int
    activity: dict[InputName, InputActivity] = field(
        default_factory=lambda: {name: InputActivity() for name in InputName})
    outputs: OutputActivity = field(default_factory=OutputActivity)
    callback_errors: int = 0
    clock_jumps: int = 0
    last_clock_jump_s: float = 0.0
    _rejected_at_report: dict[InputName, int] = field(
        default_factory=lambda: dict.fromkeys(InputName, 0))
    _errors_at_report: int = 0
    _clock_jumps_at_report: int = 0
    _stamp_jumps_at_report: int = 0

    @property
    def outputs_published(self) -> int:
        """Sets of outputs published since the start."""
        return self.outputs.published

    def on_input(self, name: InputName, now_ns: int) -> None:
        """Count a message received on ``name`` at node-clock time ``now_ns`` [ns]."""
        self.activity[name].on_input(now_ns)

    def on_output(self, output: EstimatorOutput) -> None:
        """Count a published set of outputs and track the smallest margin."""
        self.outputs.on_output(output)

    def on_callback_error(self) -> None:
        """Count an unexpected exception caught in a callback."""
        self.callback_errors += 1

    def on_clock_jump(self, back_s: float, now_ns: int) -> None:
        """The node clock went back ``back_s`` [s] to ``now_ns``: restart the period and ages.

        Receipt times of the old time would give negative ages and rates; they are forgotten
        (ages read ``unknown`` until the next message) and the period restarts now.
        """
        self.clock_jumps += 1
        self.last_clock_jump_s = back_s
        self.period_start_ns = now_ns
        for activity in self.activity.values():
            activity.received_in_period = 0
            activity.last_receipt_ns = None

    def report(self, stats: Mapping[InputName, InputStats], now_ns: int, *,
               stamp_clock: StampClock | None = None,
               incompatible: Sequence[str] | None = ()) -> DiagnosticStatus:
        """Build the status for the period ending at ``now_ns`` [ns] and start a new period.

        ``stamp_clock`` is the estimator's (its jumps of the wheel-speed stamps are reported);
        ``incompatible``, the endpoints of other nodes that cannot match one of the node's
        (:meth:`tract_estimator.ros.topic_watch.Mismatch.text`), found at this report; None if
        the node could not look.
        """
        if now_ns < self.period_start_ns:  # the clock went back with no input since
            self.on_clock_jump((self.period_start_ns - now_ns) / _NS_PER_S, now_ns)
        stamp_jumps = stamp_clock.jumps if stamp_clock is not None else 0
        elapsed_s = (now_ns - self.period_start_ns) / _NS_PER_S
        rejected_since = {name: stats[name].rejected - self._rejected_at_report[name]
                          for name in InputName}
        errors_since = self.callback_errors - self._errors_at_report
        jumps = []
        if self.clock_jumps > self._clock_jumps_at_report:
            jumps.append(f'the node clock went back {self.last_clock_jump_s:.3f} s')
        if stamp_clock is not None and stamp_jumps > self._stamp_jumps_at_report:
            jumps.append(f'the {stamp_clock.last_jump}: inputs stamped after it dropped')
        level, message = self._level(rejected_since, errors_since, stats, jumps)
        values: list[KeyValue] = []
        for name in InputName:
            activity, input_stats = self.activity[name], stats[name]
            rate = (f'{activity.received_in_period / elapsed_s:.2f}' if elapsed_s > 0.0
                    else 'n/a')
            if activity.last_receipt_ns is not None:
                age = f'{(now_ns - activity.last_receipt_ns) / _NS_PER_S:.3f}'
            else:
                age = 'unknown (the clock went back)' if self.clock_jumps else 'never'
            values += [
                KeyValue(key=f'{name} rate [Hz]', value=rate),
                KeyValue(key=f'{name} age [s]', value=age),
                KeyValue(key=f'{name} received', value=str(input_stats.received)),
                KeyValue(key=f'{name} rejected', value=str(input_stats.rejected)),
                KeyValue(key=f'{name} last rejection', value=input_stats.last_rejection),
            ]
        last = self.outputs.last_output
        min_margin = self.outputs.min_margin
        values += [
            KeyValue(key='minimum margin',
                     value=f'{min_margin:.6f}' if math.isfinite(min_margin) else 'n/a'),
            KeyValue(key='last status', value=last.status.name if last else 'n/a'),
            KeyValue(key='friction coefficient',
                     value=f'{last.record.friction_coefficient:g}' if last else 'n/a'),
            KeyValue(key='friction std',
                     value=f'{last.record.friction_std:g}' if last else 'n/a'),
            KeyValue(key='friction source',
                     value=last.record.friction_source.name if last else 'n/a'),
            KeyValue(key='outputs published', value=str(self.outputs_published)),
            KeyValue(key='callback errors', value=str(self.callback_errors)),
            KeyValue(key='node clock jumps back', value=str(self.clock_jumps)),
            KeyValue(key='wheel_speeds stamp jumps back', value=str(stamp_jumps)),
            KeyValue(key='incompatible endpoints',
                     value=('unavailable (the graph could not be read: see the log)'
                            if incompatible is None else '; '.join(incompatible) or 'none')),
        ]
        self._start_period(stats, now_ns)
        self._clock_jumps_at_report = self.clock_jumps
        self._stamp_jumps_at_report = stamp_jumps
        return DiagnosticStatus(level=level, name=self.name, message=message,
                                hardware_id=self.hardware_id, values=values)

    def _level(self, rejected_since: Mapping[InputName, int], errors_since: int,
               stats: Mapping[InputName, InputStats], jumps: list[str]) -> tuple[bytes, str]:
        phrases: list[str] = []
        if errors_since:
            phrases.append(f'{errors_since} callback error(s)')
        wheel_speeds = self.activity[InputName.WHEEL_SPEEDS]
        if self.outputs_published == 0:
            phrases.append('no output yet: waiting for wheel_speeds')
        elif wheel_speeds.received_in_period == 0:
            phrases.append('no wheel_speeds during the last period')
        stale = bool(phrases) and not errors_since
        last = self.outputs.last_output
        warnings: list[str] = []
        if last is not None and last.status is not Status.OK:
            warnings.append(f'{last.status.name}: {"; ".join(last.reasons)}')
        for name, count in rejected_since.items():
            if count:
                warnings.append(f'{count} {name} rejected ({stats[name].last_rejection})')
        if self.outputs.min_margin < 0.0:
            warnings.append(f'beyond the traction limit (minimum margin '
                            f'{self.outputs.min_margin:.3f})')
        warnings.extend(jumps)
        phrases += warnings
        if errors_since:
            level = DiagnosticStatus.ERROR
        elif stale:
            level = DiagnosticStatus.STALE
        elif warnings:
            level = DiagnosticStatus.WARN
        else:
            level = DiagnosticStatus.OK
            phrases.append(f'traction margin >= {self.outputs.min_margin:.3f}')
        return level, '; '.join(phrases)

    def _start_period(self, stats: Mapping[InputName, InputStats], now_ns: int) -> None:
        self.period_start_ns = now_ns
        for activity in self.activity.values():
            activity.received_in_period = 0
        self._rejected_at_report = {name: stats[name].rejected for name in InputName}
        self._errors_at_report = self.callback_errors
        self.outputs.min_margin = math.inf
