"""The signal map: which DBC signals carry the estimator's engine torque, gear and wheel speeds.

A YAML file (``docs/inputs.md`` documents every key with a worked example) names, per input,
the frame (by name or id) and the signal, the signal's unit and any extra scale or offset; the
DBC's own scale and offset are applied by cantools first. Loading checks the map against the
DBC and raises :class:`CanMapError` with one line naming the map file, the key and what is
allowed. The result is compiled: each numeric signal becomes ``si = factor * value + constant``
with ``value`` the DBC's physical value, and each gear signal a table from DBC value names and
raw codes to gear indices.
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from tract_estimator.can.errors import CanMapError
from tract_estimator.core.units import (
    LINEAR_SPEED_UNITS,
    SpeedUnit,
    TorqueUnit,
    radps_per_speed_unit,
)

if TYPE_CHECKING:
    from cantools.database.can import Database
    from cantools.database.can import Message as DbcFrame
    from cantools.database.can import Signal as DbcSignal

WHEELS = ('front_left', 'front_right', 'rear_left', 'rear_right')
"""The four wheel keys of ``wheel_speeds``, in the order of ``WheelSpeeds``."""

DEFAULT_FRAME_ID = 'base_link'
"""Header ``frame_id`` of the messages when the map sets none (as ``tract sim`` writes)."""

GEAR_INDEX_RANGE = (-1, 127)
"""Gear indices a map may produce: -1 reverse, 0 neutral, 1..127 forward (``int8``)."""

MAX_TIRE_RADIUS_M = 5.0
"""Largest tire radius accepted [m]: anything above is a typo (mm, or a diameter)."""

_MAX_LISTED_FRAMES = 30
"""Above this many frames, an unknown frame name lists close matches only."""


_TOP_KEYS = ('tire_radius_m', 'frame_id', 'engine_torque', 'gear', 'wheel_speeds')
_INPUTS = ('engine_torque', 'gear', 'wheel_speeds')
_TORQUE_KEYS = ('frame', 'signal', 'unit', 'reference_torque_nm', 'scale', 'offset')
_GEAR_KEYS = ('frame', 'signal', 'values', 'scale', 'offset')
_SPEEDS_KEYS = ('frame', 'unit', *WHEELS)
_WHEEL_KEYS = ('frame', 'signal', 'unit', 'sign', 'scale', 'offset')


@dataclass(frozen=True, slots=True)
class FrameKey:
    """How a frame is recognised on the bus: its arbitration id and id format."""

    arbitration_id: int
    is_extended: bool

    def __str__(self) -> str:
        """``0x2C1``, or ``0x18FEF100x`` for an extended id."""
        return f'0x{self.arbitration_id:X}{"x" if self.is_extended else ""}'


@dataclass(frozen=True, slots=True)
class TireRadius:
    """The tire radius that converts rim speeds to wheel speeds, and where it came from.

    Attributes:
        radius_m: Tire radius [m].
        source: Where it was set, e.g. ``vehicle.tire_radius_m of config/car.yaml``.
    """

    radius_m: float
    source: str


@dataclass(frozen=True, slots=True)
class SignalSource:
    """A numeric DBC signal and its conversion to the estimator's unit.

    Attributes:
        frame: The frame carrying it.
        frame_name: The frame's name in the DBC.
        signal: The signal's name in the DBC.
        unit: The unit the map gives the signal (after its extra scale and offset).
        factor: SI value per unit of the DBC's physical value.
        constant: SI value at a DBC value of 0 (``si = factor * value + constant``).
    """

    frame: FrameKey
    frame_name: str
    signal: str
    unit: str
    factor: float
    constant: float

    @property
    def label(self) -> str:
        """``FRAME.SIGNAL``, as summaries and diagnostics name it."""
        return f'{self.frame_name}.{self.signal}'

    def to_si(self, value: float) -> float:
        """The estimator's value (N m, rad/s) of a DBC physical ``value``."""
        return self.factor * value + self.constant


@dataclass(frozen=True, slots=True)
class GearSource:
    """A DBC signal that carries the gear, and how its values become gear indices.

    With a table, a decoded value is looked up by its DBC value name first, then by its raw
    code; without one, ``scale * value + offset`` must be a whole number in -1..127.

    Attributes:
        frame: The frame carrying it.
        frame_name: The frame's name in the DBC.
        signal: The signal's name in the DBC.
        by_name: DBC value name -> gear index.
        by_code: Raw code -> gear index.
        scale: Extra scale of a signal without table.
        offset: Extra offset of a signal without table.
    """

    frame: FrameKey
    frame_name: str
    signal: str
    by_name: Mapping[str, int] = field(default_factory=dict)
    by_code: Mapping[int, int] = field(default_factory=dict)
    scale: float = 1.0
    offset: float = 0.0

    @property
    def label(self) -> str:
        """``FRAME.SIGNAL``."""
        return f'{self.frame_name}.{self.signal}'

    @property
    def has_table(self) -> bool:
        """Whether the map gives a value table."""
        return bool(self.by_name or self.by_code)


@dataclass(frozen=True, slots=True)
class SignalMap:
    """A map checked against its DBC: the three inputs' signals and conversions.

    Attributes:
        path: The map file.
        engine_torque: Torque signal, converted to N m.
        gear: Gear signal.
        wheel_speeds: Wheel-speed signals, front_left, front_right, rear_left, rear_right,
            converted to rad/s, positive forward.
        frame_id: Header ``frame_id`` of the messages.
        tire_radius: The radius the linear wheel-speed units use (None when none needs it).
    """

    path: Path
    engine_torque: SignalSource
    gear: GearSource
    wheel_speeds: tuple[SignalSource, SignalSource, SignalSource, SignalSource]
    frame_id: str = DEFAULT_FRAME_ID
    tire_radius: TireRadius | None = None

    @property
    def frames(self) -> frozenset[FrameKey]:
        """Every frame the map reads."""
        return frozenset({self.engine_torque.frame, self.gear.frame,
                          *(wheel.frame for wheel in self.wheel_speeds)})

    @property
    def signal_labels(self) -> tuple[str, ...]:
        """``FRAME.SIGNAL`` of every mapped signal, without repeats, in map order."""
        labels = [self.engine_torque.label, self.gear.label,
                  *(wheel.label for wheel in self.wheel_speeds)]
        return tuple(dict.fromkeys(labels))


class _MapReader:
    """Walks the YAML document, raising one-line errors that name the file and the key."""

    def __init__(self, path: Path, database: Database, database_name: str) -> None:
        self.path = path
        self.database = database
        self.database_name = database_name
        self._by_name = {frame.name: frame for frame in database.messages}
        self._by_id: dict[int, list[DbcFrame]] = {}
        for frame in database.messages:
            self._by_id.setdefault(frame.frame_id, []).append(frame)

    def fail(self, key: str, problem: str) -> CanMapError:
        return CanMapError(f'{self.path}: {key}: {problem}')

    def section(self, document: Mapping[str, Any], key: str, allowed: tuple[str, ...]
                ) -> Mapping[str, Any]:
        value = document.get(key.rsplit('.', 1)[-1])
        if value is None:
            raise self.fail(key, 'missing')
        if not isinstance(value, Mapping):
            raise self.fail(key, f'{value!r} must be a mapping with keys {", ".join(allowed)}')
        self.check_keys(value, key, allowed)
        return value

    def check_keys(self, value: Mapping[Any, Any], key: str, allowed: tuple[str, ...]) -> None:
        for name in value:
            if name not in allowed:
                where = f'{key}.{name}' if key else str(name)
                raise self.fail(where, f'unknown key; allowed: {", ".join(allowed)}')

    def number(self, section: Mapping[str, Any], key: str, name: str, default: float) -> float:
        value = section.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise self.fail(f'{key}.{name}', f'{value!r} must be a finite number')
        return float(value)

    def frame(self, value: object, key: str) -> DbcFrame:
        if isinstance(value, bool) or value is None:
            raise self.fail(key, f'{value!r} must be a frame name or id of '
                                 f'{self.database_name}')
        if isinstance(value, str) and value in self._by_name:
            return self._by_name[value]
        frame_id: int | None = value if isinstance(value, int) else None
        if isinstance(value, str):
            try:
                frame_id = int(value, 0)
            except ValueError:
                frame_id = None
        if frame_id is not None:
            matches = self._by_id.get(frame_id, [])
            if len(matches) == 1:
                return matches[0]
            if len(matches) > 1:
                names = ', '.join(frame.name for frame in matches)
                raise self.fail(key, f'id 0x{frame_id:X} names several frames of '
                                     f'{self.database_name} ({names}): give the name')
            raise self.fail(key, f'no frame of {self.database_name} has id 0x{frame_id:X} '
                                 f'({frame_id}); {self._frame_hint(str(value))}')
        raise self.fail(key, f'{value!r} is not a frame of {self.database_name}; '
                             f'{self._frame_hint(str(value))}')

    def _frame_hint(self, wanted: str) -> str:
        names = sorted(self._by_name)
        if len(names) <= _MAX_LISTED_FRAMES:
            listed = ', '.join(f'{name} (0x{self._by_name[name].frame_id:X})'
                               for name in names)
            return f'frames: {listed}'
        close = difflib.get_close_matches(wanted, names, n=5, cutoff=0.5)
        hint = f'closest: {", ".join(close)}; ' if close else ''
        return (f'{hint}{len(names)} frames in all (list them with `python -m cantools dump '
                f'--no-strict {self.database_name}`)')

    def signal(self, frame: DbcFrame, value: object, key: str) -> DbcSignal:
        names = [signal.name for signal in frame.signals]
        if isinstance(value, str):
            for signal in frame.signals:
                if signal.name == value:
                    return signal
        shown = f'{value!r}' if value is not None else 'missing'
        raise self.fail(key, f'{shown} is not a signal of frame {frame.name} '
                             f'(0x{frame.frame_id:X}); signals: {", ".join(names)}')


def _frame_key(frame: DbcFrame) -> FrameKey:
    return FrameKey(arbitration_id=frame.frame_id, is_extended=frame.is_extended_frame)


def _yaml_document(path: Path) -> Mapping[str, Any]:
    if not path.is_file():
        raise CanMapError(f'{path}: no such map file')
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) else 'not UTF-8 text'
        raise CanMapError(f'{path}: cannot read the map: {reason}') from err
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(err, 'problem', None) or type(err).__name__
        raise CanMapError(f'{path}: not valid YAML{where}: {problem}') from err
    if not isinstance(document, Mapping):
        raise CanMapError(f'{path}: the map must be a YAML mapping with keys '
                          f'{", ".join(_INPUTS)} (see docs/inputs.md)')
    return document


def load_signal_map(path: str | os.PathLike[str], database: Database, *,
                    database_name: str = 'the DBC',
                    vehicle_tire_radius: TireRadius | None = None) -> SignalMap:
    """Read a signal map and check it against ``database``.

    Args:
        path: The YAML map file.
        database: The DBC the log or bus is decoded with.
        database_name: How errors name the DBC (its file name).
        vehicle_tire_radius: The vehicle's tire radius (``vehicle.tire_radius_m`` of the
            parameter file), used when the map sets no ``tire_radius_m``.

    Raises:
        CanMapError: The file is missing or not YAML, a key is unknown or missing, a frame,
            signal or DBC value name is not in the DBC, a unit is not known, or a linear speed
            unit has no tire radius.
    """
    map_path = Path(path)
    document = _yaml_document(map_path)
    reader = _MapReader(map_path, database, database_name)
    reader.check_keys(document, '', _TOP_KEYS)
    missing = [name for name in _INPUTS if document.get(name) is None]
    if missing:
        raise reader.fail(missing[0], f'missing; the map needs {", ".join(_INPUTS)}')
    frame_id = document.get('frame_id', DEFAULT_FRAME_ID)
    if not isinstance(frame_id, str):
        raise reader.fail('frame_id', f'{frame_id!r} must be a string (the header frame_id)')
    tire_radius = vehicle_tire_radius
    if 'tire_radius_m' in document:
        radius_m = reader.number(document, '', 'tire_radius_m', 0.0)
        if not 0.0 < radius_m <= MAX_TIRE_RADIUS_M:
            raise reader.fail('tire_radius_m', f'{radius_m!r} must be in (0, '
                                               f'{MAX_TIRE_RADIUS_M:g}] m')
        tire_radius = TireRadius(radius_m, f'tire_radius_m of {map_path}')
    torque = _torque_source(reader, reader.section(document, 'engine_torque', _TORQUE_KEYS))
    gear = _gear_source(reader, reader.section(document, 'gear', _GEAR_KEYS))
    speeds_section = reader.section(document, 'wheel_speeds', _SPEEDS_KEYS)
    wheels = tuple(_wheel_source(reader, speeds_section, wheel, tire_radius)
                   for wheel in WHEELS)
    uses_radius = any(wheel.unit in LINEAR_SPEED_UNITS for wheel in wheels)
    return SignalMap(path=map_path, engine_torque=torque, gear=gear,
                     wheel_speeds=(wheels[0], wheels[1], wheels[2], wheels[3]),
                     frame_id=frame_id, tire_radius=tire_radius if uses_radius else None)


def _torque_source(reader: _MapReader, section: Mapping[str, Any]) -> SignalSource:
    key = 'engine_torque'
    frame = reader.frame(section.get('frame'), f'{key}.frame')
    signal = reader.signal(frame, section.get('signal'), f'{key}.signal')
    unit_text = section.get('unit', TorqueUnit.NEWTON_METRE.value)
    try:
        unit = TorqueUnit(unit_text)
    except ValueError:
        raise reader.fail(f'{key}.unit', f'{unit_text!r} is not a torque unit; allowed: '
                                         f'{", ".join(item.value for item in TorqueUnit)}'
                          ) from None
    scale = reader.number(section, key, 'scale', 1.0)
    offset = reader.number(section, key, 'offset', 0.0)
    if scale == 0.0:
        raise reader.fail(f'{key}.scale', '0.0 would make every torque the same')
    unit_factor = 1.0
    if unit is TorqueUnit.PERCENT:
        if 'reference_torque_nm' not in section:
            raise reader.fail(f'{key}.reference_torque_nm',
                              "missing; unit '%' needs the torque that 100 % stands for [N m]")
        reference_nm = reader.number(section, key, 'reference_torque_nm', 0.0)
        if not reference_nm > 0.0:
            raise reader.fail(f'{key}.reference_torque_nm', f'{reference_nm!r} must be > 0 N m')
        unit_factor = reference_nm / 100.0
    elif 'reference_torque_nm' in section:
        raise reader.fail(f'{key}.reference_torque_nm', "only with unit '%'")
    return SignalSource(frame=_frame_key(frame), frame_name=frame.name, signal=signal.name,
                        unit=unit.value, factor=unit_factor * scale,
                        constant=unit_factor * offset)


def _code_range(signal: DbcSignal, named: bool) -> tuple[float, float]:
    """The values an integer key of ``gear.values`` can match.

    Raw codes for a signal with DBC value names (cantools reports those with their name), else
    the DBC's physical values, ``scale * raw + offset``.
    """
    if signal.is_signed:
        low, high = -(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1
    else:
        low, high = 0, (1 << signal.length) - 1
    if named:
        return float(low), float(high)
    ends = sorted((signal.scale * low + signal.offset, signal.scale * high + signal.offset))
    return ends[0], ends[1]


def _gear_index(reader: _MapReader, key: str, value: object) -> int:
    low, high = GEAR_INDEX_RANGE
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise reader.fail(key, f'{value!r} must be a gear index, an integer: 1..N forward, '
                               '0 neutral (also park), -1 reverse')
    return value


def _gear_source(reader: _MapReader, section: Mapping[str, Any]) -> GearSource:
    key = 'gear'
    frame = reader.frame(section.get('frame'), f'{key}.frame')
    signal = reader.signal(frame, section.get('signal'), f'{key}.signal')
    choices = {str(name): int(code) for code, name in (signal.choices or {}).items()}
    listed = ', '.join(f'{name} ({code})' for name, code in choices.items())
    values = section.get('values')
    label = f'{frame.name}.{signal.name}'
    if values is None:
        if choices:
            raise reader.fail(f'{key}.values', f'missing; {label} has DBC values ({listed}): '
                                               'map each one used to a gear index')
        return GearSource(frame=_frame_key(frame), frame_name=frame.name, signal=signal.name,
                          scale=reader.number(section, key, 'scale', 1.0),
                          offset=reader.number(section, key, 'offset', 0.0))
    if 'scale' in section or 'offset' in section:
        raise reader.fail(f'{key}.scale', 'not with gear.values: the table maps the DBC '
                                          'values themselves')
    if not isinstance(values, Mapping) or not values:
        raise reader.fail(f'{key}.values', f'{values!r} must be a mapping of DBC value names '
                                           'or raw codes to gear indices')
    by_name: dict[str, int] = {}
    by_code: dict[int, int] = {}
    low, high = _code_range(signal, named=bool(choices))
    for code, gear in values.items():
        entry = f'{key}.values.{code}'
        index = _gear_index(reader, entry, gear)
        if isinstance(code, bool):
            raise reader.fail(entry, f'YAML reads {code!r} as a boolean: quote the name')
        if isinstance(code, str):
            if code not in choices:
                allowed = f'values: {listed}' if choices else 'it has no value names'
                raise reader.fail(entry, f'{code!r} is not a value name of {label}; '
                                         f'{allowed}; or give a raw code (an integer)')
            by_name[code] = index
        elif isinstance(code, int):
            if not low <= code <= high:
                raise reader.fail(entry, f'code {code} is outside the values of {label} '
                                         f'({signal.length} bits: {low:g}..{high:g})')
            by_code[code] = index
        else:
            raise reader.fail(entry, f'{code!r} must be a DBC value name or a raw code')
    return GearSource(frame=_frame_key(frame), frame_name=frame.name, signal=signal.name,
                      by_name=by_name, by_code=by_code)


def _speed_factor(unit: SpeedUnit, tire_radius: TireRadius | None) -> float:
    """rad/s per unit; the caller has checked that a linear unit has a radius."""
    return radps_per_speed_unit(unit, None if tire_radius is None else tire_radius.radius_m)


def _wheel_source(reader: _MapReader, speeds: Mapping[str, Any], wheel: str,
                  tire_radius: TireRadius | None) -> SignalSource:
    key = f'wheel_speeds.{wheel}'
    entry = speeds.get(wheel)
    if entry is None:
        raise reader.fail(key, f'missing; wheel_speeds needs {", ".join(WHEELS)}')
    if isinstance(entry, str):
        entry = {'signal': entry}
    if not isinstance(entry, Mapping):
        raise reader.fail(key, f'{entry!r} must be a signal name or a mapping with keys '
                               f'{", ".join(_WHEEL_KEYS)}')
    reader.check_keys(entry, key, _WHEEL_KEYS)
    frame_value = entry.get('frame', speeds.get('frame'))
    frame_key = f'{key}.frame' if 'frame' in entry else 'wheel_speeds.frame'
    if frame_value is None:
        raise reader.fail(f'{key}.frame', 'missing: give it here or as wheel_speeds.frame')
    frame = reader.frame(frame_value, frame_key)
    signal = reader.signal(frame, entry.get('signal'), f'{key}.signal')
    unit_key = f'{key}.unit' if 'unit' in entry else 'wheel_speeds.unit'
    unit_text = entry.get('unit', speeds.get('unit'))
    if unit_text is None:
        raise reader.fail(f'{key}.unit', 'missing: give it here or as wheel_speeds.unit; '
                                         f'allowed: {", ".join(item.value for item in SpeedUnit)}')
    try:
        unit = SpeedUnit(unit_text)
    except ValueError:
        raise reader.fail(unit_key, f'{unit_text!r} is not a speed unit; allowed: '
                                    f'{", ".join(item.value for item in SpeedUnit)}') from None
    if unit in LINEAR_SPEED_UNITS and tire_radius is None:
        raise reader.fail(unit_key, f'{unit.value!r} needs the tire radius: give --params FILE '
                                    '(vehicle.tire_radius_m) or tire_radius_m in the map')
    sign = entry.get('sign', 1)
    if isinstance(sign, bool) or sign not in (1, -1):
        raise reader.fail(f'{key}.sign', f'{sign!r} must be 1 or -1 (-1 when the signal is '
                                         'positive rolling backwards)')
    scale = reader.number(entry, key, 'scale', 1.0)
    offset = reader.number(entry, key, 'offset', 0.0)
    if scale == 0.0:
        raise reader.fail(f'{key}.scale', '0.0 would make every speed the same')
    unit_factor = sign * _speed_factor(unit, tire_radius)
    return SignalSource(frame=_frame_key(frame), frame_name=frame.name, signal=signal.name,
                        unit=unit.value, factor=unit_factor * scale,
                        constant=unit_factor * offset)
