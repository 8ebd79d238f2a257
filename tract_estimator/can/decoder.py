"""Frames in, estimator inputs out: decoding with cantools through a signal map.

:class:`InputDecoder` takes one CAN frame at a time (from a log or a live bus) with the stamp
it should carry, and returns the input samples that frame completes: an engine torque, a gear,
a set of wheel speeds. It counts everything it cannot use, so that the import's summary and the
bridge's diagnostics report it; it never raises on bad data.

Wheel speeds may come in one frame or several. A ``WheelSpeeds`` sample is produced on the
frame that completes a **fresh set**: every wheel has received a value since the last sample
was produced; the sample holds the latest value of each wheel and the stamp of that frame. With
all four wheels in one frame this is one sample per frame; with the fronts and the rears in two
frames, one sample per pair, on the later frame; if one of the frames stops, no sample is
produced (and the estimator's wheel-speed timeout sees it).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from cantools.database.errors import DecodeError
from cantools.database.namedsignalvalue import NamedSignalValue

from tract_estimator.can.database import one_line
from tract_estimator.can.mapping import GEAR_INDEX_RANGE, FrameKey, GearSource, SignalSource
from tract_estimator.runtime import GearSample, InputName, TorqueSample, WheelSpeedSample

if TYPE_CHECKING:
    from cantools.database.can import Database
    from cantools.database.can import Message as DbcFrame

    from tract_estimator.can.mapping import SignalMap

InputSample = TorqueSample | GearSample | WheelSpeedSample
"""What a frame can produce."""

_INTEGRAL_TOLERANCE = 1e-6
"""How far from a whole number a gear value without table may be (float scaling)."""


@dataclass(slots=True)
class DecodeCounts:
    """What happened to the frames offered to an :class:`InputDecoder`.

    Attributes:
        frames: Frames offered (data, remote and error frames).
        decoded: Frames the map reads, decoded.
        not_mapped: Frames of the DBC that carry no mapped signal.
        unknown: Data frames whose id is not in the DBC.
        decode_errors: Mapped frames cantools could not decode (too short, ...).
        skipped_frames: Remote and error frames, which carry no signals.
        unavailable: Per ``FRAME.SIGNAL``: values that were a DBC value name (such as an
            "invalid" or "SNA" code) of a numeric signal, or not finite, hence not used.
        gear_codes_skipped: Per gear code (value name or number): gear values not in the map
            (or not a valid gear index), whose message was skipped.
        messages: Samples produced per input.
        last_decode_error: The latest decode error, one line ('' if none yet).
    """

    frames: int = 0
    decoded: int = 0
    not_mapped: int = 0
    unknown: int = 0
    decode_errors: int = 0
    skipped_frames: int = 0
    unavailable: Counter[str] = field(default_factory=Counter)
    gear_codes_skipped: Counter[str] = field(default_factory=Counter)
    messages: Counter[InputName] = field(default_factory=Counter)
    last_decode_error: str = ''


@dataclass(frozen=True, slots=True)
class _Route:
    """What to take from one mapped frame."""

    frame: DbcFrame
    torque: SignalSource | None
    gear: GearSource | None
    wheels: tuple[tuple[int, SignalSource], ...]


class InputDecoder:
    """Decodes frames through a signal map into torque, gear and wheel-speed samples.

    Args:
        signal_map: The map, loaded against ``database``.
        database: The DBC.
    """

    def __init__(self, signal_map: SignalMap, database: Database) -> None:
        """Index the mapped frames and every frame id of the DBC."""
        self.signal_map = signal_map
        self.counts = DecodeCounts()
        self.last_value_ns: dict[str, int] = {}
        """Stamp of the latest usable value of each mapped ``FRAME.SIGNAL``."""
        frames = {FrameKey(frame.frame_id, frame.is_extended_frame): frame
                  for frame in database.messages}
        self._known = frozenset(frames)
        routes: dict[FrameKey, _Route] = {}
        for key in signal_map.frames:
            wheels = tuple((index, wheel) for index, wheel in enumerate(signal_map.wheel_speeds)
                           if wheel.frame == key)
            routes[key] = _Route(
                frame=frames[key],
                torque=signal_map.engine_torque if signal_map.engine_torque.frame == key
                else None,
                gear=signal_map.gear if signal_map.gear.frame == key else None,
                wheels=wheels)
        self._routes = routes
        self._wheel_values: list[float] = [0.0] * 4
        self._wheel_fresh = [False] * 4

    def feed(self, *, arbitration_id: int, is_extended: bool, data: bytes, stamp_ns: int,
             is_remote: bool = False, is_error: bool = False) -> list[InputSample]:
        """Decode one frame stamped ``stamp_ns`` [ns]; return the samples it completes."""
        counts = self.counts
        counts.frames += 1
        if is_remote or is_error:
            counts.skipped_frames += 1
            return []
        key = FrameKey(arbitration_id, is_extended)
        route = self._routes.get(key)
        if route is None:
            if key in self._known:
                counts.not_mapped += 1
            else:
                counts.unknown += 1
            return []
        try:
            values = route.frame.decode(bytes(data), decode_choices=True, scaling=True,
                                        allow_truncated=False, allow_excess=True)
        except (DecodeError, ValueError, KeyError, IndexError, TypeError) as err:
            counts.decode_errors += 1
            counts.last_decode_error = (f'{route.frame.name} ({key}), {len(data)} bytes: '
                                        f'{one_line(err) or type(err).__name__}')
            return []
        if not isinstance(values, Mapping):  # only AUTOSAR containers decode to a list
            counts.decode_errors += 1
            counts.last_decode_error = f'{route.frame.name} ({key}): a container frame'
            return []
        counts.decoded += 1
        samples: list[InputSample] = []
        if route.torque is not None:
            torque_nm = self._number(values, route.torque, stamp_ns)
            if torque_nm is not None:
                samples.append(TorqueSample(stamp_ns=stamp_ns, torque_nm=torque_nm))
                counts.messages[InputName.ENGINE_TORQUE] += 1
        if route.gear is not None:
            gear = self._gear(values, route.gear, stamp_ns)
            if gear is not None:
                samples.append(GearSample(stamp_ns=stamp_ns, gear=gear))
                counts.messages[InputName.GEAR] += 1
        if route.wheels:
            speeds = self._wheel_speeds(values, route.wheels, stamp_ns)
            if speeds is not None:
                samples.append(speeds)
                counts.messages[InputName.WHEEL_SPEEDS] += 1
        return samples

    def _number(self, values: Mapping[str, object], source: SignalSource,
                stamp_ns: int) -> float | None:
        """The SI value of a numeric signal, or None when it is absent or not usable."""
        if source.signal not in values:  # a multiplexed signal of another mux value
            return None
        value = values[source.signal]
        if isinstance(value, NamedSignalValue) or not isinstance(value, int | float) or (
                not math.isfinite(value)):
            self.counts.unavailable[source.label] += 1
            return None
        self.last_value_ns[source.label] = stamp_ns
        return source.to_si(float(value))

    def _gear(self, values: Mapping[str, object], source: GearSource,
              stamp_ns: int) -> int | None:
        if source.signal not in values:
            return None
        value = values[source.signal]
        gear: int | None = None
        if isinstance(value, NamedSignalValue):
            code_text = str(value.name)
            gear = source.by_name.get(value.name, source.by_code.get(int(value.value)))
        elif isinstance(value, int | float) and math.isfinite(value):
            code_text = f'{value:g}'
            if source.has_table:
                gear = source.by_code.get(int(value)) if float(value).is_integer() else None
            else:
                scaled = source.scale * value + source.offset
                nearest = round(scaled)
                low, high = GEAR_INDEX_RANGE
                if abs(scaled - nearest) <= _INTEGRAL_TOLERANCE and low <= nearest <= high:
                    gear = nearest
        else:
            code_text = repr(value)
        if gear is None:
            self.counts.gear_codes_skipped[code_text] += 1
            return None
        self.last_value_ns[source.label] = stamp_ns
        return gear

    def _wheel_speeds(self, values: Mapping[str, object],
                      wheels: tuple[tuple[int, SignalSource], ...],
                      stamp_ns: int) -> WheelSpeedSample | None:
        updated = False
        for index, source in wheels:
            speed = self._number(values, source, stamp_ns)
            if speed is not None:
                self._wheel_values[index] = speed
                self._wheel_fresh[index] = True
                updated = True
        if not updated or not all(self._wheel_fresh):
            return None
        self._wheel_fresh = [False] * 4
        front_left, front_right, rear_left, rear_right = self._wheel_values
        return WheelSpeedSample(stamp_ns=stamp_ns,
                                wheel_speeds_radps=(front_left, front_right, rear_left,
                                                    rear_right))
