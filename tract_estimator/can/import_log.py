"""``tract import-can``: a CAN log decoded through a DBC and a signal map into an MCAP bag.

The bag holds ``engine_torque``, ``gear`` and ``wheel_speeds`` in the package's own message
types, ready for ``tract replay``. Each message is stamped with the time of the frame that
produced it, and its log time is that same stamp. The bag is written under a temporary name
and renamed when complete.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tract_estimator.bag import BagWriter, OfferedQos, OutputSet
from tract_estimator.can.decoder import DecodeCounts, InputDecoder
from tract_estimator.can.errors import CanInputError, CanLogError
from tract_estimator.can.log_reader import CanLogReader, LogProblem
from tract_estimator.messages.cdr import (
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.messages.topics import INPUT_TOPICS, topic_name
from tract_estimator.runtime import GearSample, InputName, TorqueSample, WheelSpeedSample

if TYPE_CHECKING:
    from cantools.database.can import Database

    from tract_estimator.can.mapping import SignalMap, TireRadius

_NS_PER_S = 1_000_000_000
_PROGRESS_EVERY_FRAMES = 4096


class ImportInterrupted(Exception):  # noqa: N818 -- a stop asked for, not an error
    """The import was stopped (SIGINT, SIGTERM) before the end: nothing was written."""


@dataclass(slots=True)
class ImportSummary:
    """What an import read, decoded and wrote.

    Attributes:
        log_path: The log.
        log_format: Its format, e.g. ``Vector BLF``.
        out_path: The bag written.
        frames_read: Frames the log reader returned.
        malformed: Lines (records) of the log that could not be read.
        problems: The first malformed lines, described.
        bad_timestamps: Frames skipped for a negative or non-finite timestamp.
        counts: What the decoder did with the frames.
        first_stamp_ns: Stamp of the first message written [ns], None without any.
        last_stamp_ns: Stamp of the last message written [ns].
        tire_radius: The tire radius the wheel speeds were converted with, if needed.
    """

    log_path: Path
    log_format: str
    out_path: Path
    frames_read: int = 0
    malformed: int = 0
    problems: list[LogProblem] = field(default_factory=list)
    bad_timestamps: int = 0
    counts: DecodeCounts = field(default_factory=DecodeCounts)
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None
    tire_radius: TireRadius | None = None

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message written [s]."""
        if self.first_stamp_ns is None or self.last_stamp_ns is None:
            return 0.0
        return (self.last_stamp_ns - self.first_stamp_ns) / _NS_PER_S

    def message_count(self, name: InputName) -> int:
        """Messages written on input ``name``."""
        return self.counts.messages[name]

    def as_dict(self) -> dict[str, Any]:
        """The summary as plain JSON-ready values."""
        counts = self.counts
        return {
            'log': str(self.log_path),
            'log_format': self.log_format,
            'output': str(self.out_path),
            'frames_read': self.frames_read,
            'malformed_lines': self.malformed,
            'bad_timestamps': self.bad_timestamps,
            'frames_decoded': counts.decoded,
            'frames_not_mapped': counts.not_mapped,
            'unknown_frames': counts.unknown,
            'decode_errors': counts.decode_errors,
            'remote_or_error_frames': counts.skipped_frames,
            'messages': {name.value: counts.messages[name] for name in InputName},
            'gear_codes_skipped': dict(sorted(counts.gear_codes_skipped.items())),
            'unavailable_values': dict(sorted(counts.unavailable.items())),
            'first_stamp_ns': self.first_stamp_ns,
            'last_stamp_ns': self.last_stamp_ns,
            'duration_s': self.duration_s,
            'tire_radius_m': self.tire_radius.radius_m if self.tire_radius else None,
            'problems': [str(problem) for problem in self.problems],
        }

    def format_text(self) -> str:
        """The summary as aligned lines, as ``tract import-can`` prints it."""
        counts = self.counts
        messages = ', '.join(f'{counts.messages[name]} {name.value}' for name in InputName)
        lines = [
            f'log        {self.log_path} ({self.log_format}): {self.frames_read} frames read, '
            f'{self.malformed} malformed lines',
            f'frames     {counts.decoded} decoded, {counts.not_mapped} not used by the map, '
            f'{counts.unknown} unknown, {counts.decode_errors} decode errors, '
            f'{counts.skipped_frames} remote/error',
            f'messages   {messages}',
        ]
        if self.tire_radius is not None:
            lines.append(f'tire       radius {self.tire_radius.radius_m:g} m '
                         f'({self.tire_radius.source})')
        if self.first_stamp_ns is not None and self.last_stamp_ns is not None:
            lines.append(f'time span  {self.duration_s:.6f} s, {_utc(self.first_stamp_ns)} to '
                         f'{_utc(self.last_stamp_ns)}')
        lines.append(f'output     {self.out_path}')
        return '\n'.join(lines)

    def warnings(self) -> list[str]:
        """One line per kind of problem met, for standard error; empty when there was none."""
        counts = self.counts
        found: list[str] = []
        if self.malformed:
            shown = '; '.join(str(problem) for problem in self.problems[:3])
            more = f' (and {self.malformed - 3} more)' if self.malformed > 3 else ''
            found.append(f'{self.malformed} malformed lines skipped: {shown}{more}')
        if self.bad_timestamps:
            found.append(f'{self.bad_timestamps} frames skipped: negative or non-finite '
                         'timestamp')
        if counts.decode_errors:
            found.append(f'{counts.decode_errors} frames did not decode; last: '
                         f'{counts.last_decode_error}')
        if counts.gear_codes_skipped:
            codes = ', '.join(f'{code!r} x{number}'
                              for code, number in sorted(counts.gear_codes_skipped.items()))
            found.append(f'{counts.gear_codes_skipped.total()} gear messages skipped, codes '
                         f'not in gear.values: {codes}')
        if counts.unavailable:
            values = ', '.join(f'{label} x{number}'
                               for label, number in sorted(counts.unavailable.items()))
            found.append(f'values not used (a DBC value name such as "invalid", or not '
                         f'finite): {values}')
        for name in InputName:
            if not counts.messages[name]:
                found.append(f'no {name.value} message: no frame of the log carried its '
                             'signals (check the map against the log)')
        return found


def _utc(stamp_ns: int) -> str:
    moment = datetime.fromtimestamp(stamp_ns // _NS_PER_S, tz=UTC)
    return f'{moment:%Y-%m-%dT%H:%M:%S}.{stamp_ns % _NS_PER_S:09d}Z'


def _same_file(first: Path, second: Path) -> bool:
    try:
        return first.exists() and second.exists() and os.path.samefile(first, second)
    except OSError:
        return False


def import_can_log(log_path: str | os.PathLike[str], *, signal_map: SignalMap,
                   database: Database, out_path: str | os.PathLike[str], namespace: str = '',
                   progress: Callable[[float], None] | None = None,
                   should_stop: Callable[[], bool] | None = None) -> ImportSummary:
    """Decode the frames of a CAN log into a bag of the estimator's inputs.

    Args:
        log_path: A ``.log``, ``.asc``, ``.blf`` or ``.trc`` file.
        signal_map: The map, loaded against ``database``.
        database: The DBC.
        out_path: The bag to write (MCAP); replaced only once complete.
        namespace: Namespace of the topics (``''``: ``/engine_torque`` and so on).
        progress: Called with the fraction of the log read, now and then.
        should_stop: Polled once per frame; True stops the import (nothing is written).

    Raises:
        CanLogError: The log cannot be read, or holds no frame at all.
        CanInputError: The output cannot be written where asked.
        BagError: The message definitions are not installed.
        ImportInterrupted: ``should_stop`` returned True.
    """
    log = Path(log_path)
    out = Path(out_path)
    if _same_file(log, out):
        raise CanLogError(f'{out}: the output would overwrite the log itself')
    if not out.parent.is_dir():
        raise CanInputError(f'{out}: the directory {out.parent} does not exist')
    # Renamed into place when the whole import has succeeded (a log found empty only at its
    # end leaves no bag either).
    with CanLogReader(log) as reader, OutputSet(inputs=(log,)) as output_set:
        summary = ImportSummary(log_path=log, log_format=reader.format_name, out_path=out,
                                tire_radius=signal_map.tire_radius)
        decoder = InputDecoder(signal_map, database)
        summary.counts = decoder.counts
        frame_id = signal_map.frame_id
        with BagWriter(out, output_set=output_set) as writer:
            channels = {name: writer.add_topic(topic_name(namespace, name.value),
                                               INPUT_TOPICS[name.value],
                                               qos=OfferedQos.SENSOR_DATA)
                        for name in InputName}
            for frame in reader.frames():
                if should_stop is not None and should_stop():
                    raise ImportInterrupted(f'{log}: stopped after {reader.frames_read} frames')
                timestamp = frame.timestamp
                if not math.isfinite(timestamp) or timestamp < 0.0:
                    summary.bad_timestamps += 1
                    continue
                stamp_ns = round(timestamp * _NS_PER_S)
                samples = decoder.feed(arbitration_id=frame.arbitration_id,
                                       is_extended=frame.is_extended_id, data=bytes(frame.data),
                                       stamp_ns=stamp_ns, is_remote=frame.is_remote_frame,
                                       is_error=frame.is_error_frame)
                for sample in samples:
                    if isinstance(sample, TorqueSample):
                        writer.write(channels[InputName.ENGINE_TORQUE], stamp_ns,
                                     encode_engine_torque(stamp_ns, frame_id, sample.torque_nm))
                    elif isinstance(sample, GearSample):
                        writer.write(channels[InputName.GEAR], stamp_ns,
                                     encode_gear_state(stamp_ns, frame_id, sample.gear))
                    elif isinstance(sample, WheelSpeedSample):
                        writer.write(channels[InputName.WHEEL_SPEEDS], stamp_ns,
                                     encode_wheel_quad(stamp_ns, frame_id,
                                                       sample.wheel_speeds_radps))
                    if summary.first_stamp_ns is None or stamp_ns < summary.first_stamp_ns:
                        summary.first_stamp_ns = stamp_ns
                    if summary.last_stamp_ns is None or stamp_ns > summary.last_stamp_ns:
                        summary.last_stamp_ns = stamp_ns
                if progress is not None and reader.frames_read % _PROGRESS_EVERY_FRAMES == 0:
                    progress(reader.fraction_read())
        summary.frames_read = reader.frames_read
        summary.malformed = reader.malformed
        summary.problems = list(reader.problems)
        if not reader.frames_read:
            detail = (f'{reader.malformed} malformed lines, first {reader.problems[0]}'
                      if reader.problems else 'the file is empty')
            raise CanLogError(f'{log}: no CAN frame could be read as a {reader.format_name} '
                              f'({detail})')
    if progress is not None:
        progress(1.0)
    return summary
