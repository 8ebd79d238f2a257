"""The ``inputs.*`` parameters: where each input comes from, in which type and unit.

One description serves the node (which declares :data:`INPUT_PARAMETERS` and subscribes each
input on its topic with its type) and the tools (``tract replay`` finds the inputs in a bag by
the same topics and types, and converts them the same way). ``<input>`` is ``engine_torque``,
``gear`` or ``wheel_speeds``:

* ``inputs.<input>.topic``: the topic, relative (resolved in the node's namespace, as the
  defaults ``engine_torque``, ``gear``, ``wheel_speeds`` are) or absolute;
* ``inputs.<input>.type``: the message type, the estimator's own by default, or a standard one
  (:data:`~tract_estimator.runtime.adapters.INPUT_TYPES`);
* ``inputs.engine_torque.unit`` (``N*m``, ``%`` with ``inputs.engine_torque.reference_torque_nm``)
  and ``inputs.wheel_speeds.unit`` (``rad/s``, ``rpm``, ``km/h``, ``m/s``, ``mph``; the linear
  ones with ``vehicle.tire_radius_m``), the unit names of the CAN signal maps;
* ``inputs.wheel_speeds.joint_names`` and ``inputs.wheel_speeds.signs``: the JointState joints
  and a sign for front_left, front_right, rear_left, rear_right;
* ``inputs.gear.values``: the gear table, a list of ``'code:index'`` strings (ROS parameters have
  no maps; rcl loads a string list), or ``['identity']`` to take the code as the gear index.

The estimator's own types take no unit, sign or table: their fields are defined in rad/s, N m
and gear indices, and keep the straight CDR path of the bag tools.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, cast

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.parameter_schema import (
    ParameterKind,
    ParameterSpec,
    unknown_problem,
    value_problem,
)
from tract_estimator.config.params_file import DEFAULT_NODE_NAME, read_parameter_file
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.ranges import Range
from tract_estimator.core.units import LINEAR_SPEED_UNITS, SpeedUnit, TorqueUnit
from tract_estimator.runtime import InputName
from tract_estimator.runtime.adapters import (
    DEFAULT_JOINT_NAMES,
    GEAR_CODE_RANGES,
    GEAR_INDEX_RANGE,
    INPUT_TYPES,
    WHEELS,
    GearAdapter,
    InputAdapters,
    InputType,
    TorqueAdapter,
    WheelSpeedAdapter,
)

INPUTS_GROUP = 'inputs'

IDENTITY_TABLE = 'identity'
"""The one entry of ``inputs.gear.values`` that takes each code as the gear index."""

MAX_REFERENCE_TORQUE_NM = 100_000.0
"""Largest ``inputs.engine_torque.reference_torque_nm`` [N m]."""

_TIRE_RADIUS = 'vehicle.tire_radius_m'
_S = ParameterKind.STRING


def _types(name: InputName) -> tuple[str, ...]:
    return tuple(type_.value for type_ in INPUT_TYPES[name])


INPUT_PARAMETERS: tuple[ParameterSpec, ...] = (
    *(spec for name in InputName for spec in (
        ParameterSpec(f'{INPUTS_GROUP}.{name}.topic', _S, name.value,
                      f'Topic of the {name.value.replace("_", " ")}: relative (in the node '
                      'namespace) or absolute', required=False, read_only=True),
        ParameterSpec(f'{INPUTS_GROUP}.{name}.type', _S, INPUT_TYPES[name][0].value,
                      f'Message type of {name}', required=False, choices=_types(name),
                      read_only=True))),
    ParameterSpec(f'{INPUTS_GROUP}.engine_torque.unit', _S, TorqueUnit.NEWTON_METRE.value,
                  'Unit of a std_msgs torque: N*m, or % of reference_torque_nm',
                  required=False, choices=tuple(unit.value for unit in TorqueUnit)),
    ParameterSpec(f'{INPUTS_GROUP}.engine_torque.reference_torque_nm', ParameterKind.DOUBLE,
                  0.0, 'The torque 100 % stands for, with unit % [N m]', required=False,
                  range=Range(0.0, MAX_REFERENCE_TORQUE_NM, 'N m',
                              'the largest engine or motor torque a reference could be; 0 '
                              "while the unit is not '%'")),
    ParameterSpec(f'{INPUTS_GROUP}.gear.values', ParameterKind.STRING_ARRAY, (IDENTITY_TABLE,),
                  "Gear table of a std_msgs gear code, 'code:index' each (e.g. ['1:1', "
                  "'78:0', '82:-1']: index -1 reverse, 0 neutral); ['identity']: the code is "
                  'the gear index', required=False),
    ParameterSpec(f'{INPUTS_GROUP}.wheel_speeds.unit', _S, SpeedUnit.RADIANS_PER_SECOND.value,
                  'Unit of the JointState velocities; km/h, m/s and mph are rim speeds, '
                  'divided by vehicle.tire_radius_m', required=False,
                  choices=tuple(unit.value for unit in SpeedUnit)),
    ParameterSpec(f'{INPUTS_GROUP}.wheel_speeds.joint_names', ParameterKind.STRING_ARRAY,
                  DEFAULT_JOINT_NAMES, 'JointState joints of the front_left, front_right, '
                  'rear_left, rear_right wheels', required=False),
    ParameterSpec(f'{INPUTS_GROUP}.wheel_speeds.signs', ParameterKind.INTEGER_ARRAY,
                  (1, 1, 1, 1), 'Sign of each JointState velocity (1 or -1; fl, fr, rl, rr) '
                  'that makes it positive rolling forward', required=False),
)
"""Every ``inputs.*`` parameter, in the order ``--help`` lists them."""

_SPECS = MappingProxyType({spec.name: spec for spec in INPUT_PARAMETERS})

_TOPIC_NAME = re.compile(r'/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')

_DEFAULT_TOPICS: Mapping[InputName, str] = MappingProxyType({name: name.value
                                                             for name in InputName})


def topic_name_problem(topic: str) -> str | None:
    """Why ``topic`` is not a topic name the tools can resolve (None when it is).

    Relative (``wheel_speeds``, ``vehicle/speeds``) and absolute (``/vehicle/speeds``) names
    are; ``~`` (private) names and substitutions are not.
    """
    if _TOPIC_NAME.fullmatch(topic):
        return None
    return ('not a ROS topic name: tokens of letters, digits and _ (not starting with a '
            'digit) joined by /, relative like wheel_speeds or absolute like /car/wheel_speeds')


@dataclass(frozen=True, slots=True)
class InputsConfig:
    """Where each input comes from and how it becomes a sample.

    Attributes:
        topics: Each input's topic as configured, relative or absolute.
        adapters: Each input's type, unit and conversion.
    """

    topics: Mapping[InputName, str] = field(default_factory=lambda: _DEFAULT_TOPICS)
    adapters: InputAdapters = field(default_factory=InputAdapters)

    def topic(self, name: InputName) -> str:
        """The topic of input ``name``."""
        return self.topics[name]

    def type_of(self, name: InputName) -> InputType:
        """The message type of input ``name``."""
        return self.adapters.type_of(name)

    @property
    def native(self) -> bool:
        """Whether every input comes in the estimator's own type (then nothing converts)."""
        return all(self.type_of(name).native for name in InputName)

    def __reduce__(self) -> tuple[Any, tuple[dict[InputName, str], InputAdapters]]:
        """Pickled as its topics (a plain dict) and adapters: a fleet task carries it."""
        return _inputs_config, (dict(self.topics), self.adapters)


def _inputs_config(topics: dict[InputName, str], adapters: InputAdapters) -> InputsConfig:
    """An InputsConfig back from :meth:`InputsConfig.__reduce__`'s parts."""
    return InputsConfig(topics=MappingProxyType(topics), adapters=adapters)


def _full_type_name(text: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``; anything else as given."""
    parts = text.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else text


def _gear_code(text: str) -> int:
    text = text.strip()
    if text.lower().lstrip('-+').startswith('0x'):
        return int(text, 16)
    return int(text)


class _Reader:
    """Reads the ``inputs.*`` values of a flat parameter dict, collecting problems."""

    def __init__(self, flat: Mapping[str, object]) -> None:
        self.flat = flat
        self.problems: list[str] = []

    def value(self, name: str) -> object:
        """The checked value of parameter ``name``; its default (and a problem) if mistyped."""
        spec = _SPECS[name]
        value = self.flat.get(name, spec.default)
        problem = value_problem(spec, value)
        if problem is not None:
            self.problems.append(problem)
            return spec.default
        return value

    def number(self, name: str) -> float:
        """A DOUBLE parameter."""
        return float(cast(float, self.value(name)))

    def strings(self, name: str) -> tuple[str, ...]:
        """A STRING_ARRAY parameter."""
        return tuple(str(item) for item in cast(list[str], self.value(name)))

    def integers(self, name: str) -> tuple[int, ...]:
        """An INTEGER_ARRAY parameter."""
        return tuple(int(item) for item in cast(list[int], self.value(name)))

    def choice(self, name: str) -> str | None:
        """A STRING parameter that must be one of its choices; None (and a problem) if not.

        A type may be given as ``pkg/Type``: it stands for ``pkg/msg/Type``.
        """
        spec = _SPECS[name]
        value = self.flat.get(name, spec.default)
        if isinstance(value, str) and name.endswith('.type'):
            value = _full_type_name(value)
        problem = value_problem(spec, value)
        if problem is not None:
            self.problems.append(problem)
            return None
        return str(value)

    def fail(self, name: str, text: str) -> None:
        """Record a problem of parameter ``name``, with its value."""
        self.problems.append(f'{name} = {self.flat.get(name, _SPECS[name].default)!r}: {text}')


def _unknown_keys(flat: Mapping[str, object]) -> list[str]:
    problems = []
    for name in flat:
        if name.split('.', 1)[0] != INPUTS_GROUP or name in _SPECS:
            continue
        if name.startswith(f'{INPUTS_GROUP}.gear.values.'):
            problems.append(f"{name}: inputs.gear.values is a list of 'code:index' strings, "
                            "not a map (ROS parameters have none): write ['1:1', '78:0']")
            continue
        problems.append(unknown_problem(name, INPUT_PARAMETERS))
    return problems


def _topics(reader: _Reader) -> dict[InputName, str]:
    topics: dict[InputName, str] = {}
    seen: dict[str, InputName] = {}
    for name in InputName:
        key = f'{INPUTS_GROUP}.{name}.topic'
        topic = str(reader.value(key))
        problem = topic_name_problem(topic)
        if problem is not None:
            reader.fail(key, problem)
        elif topic in seen:
            reader.fail(key, f'the topic of {INPUTS_GROUP}.{seen[topic]}.topic too; each input '
                             'needs its own')
        seen.setdefault(topic, name)
        topics[name] = topic
    return topics


def _torque_adapter(reader: _Reader) -> TorqueAdapter | None:
    prefix = f'{INPUTS_GROUP}.engine_torque'
    type_text = reader.choice(f'{prefix}.type')
    unit_text = reader.choice(f'{prefix}.unit')
    reference = reader.number(f'{prefix}.reference_torque_nm')
    if type_text is None or unit_text is None:
        return None
    type_, unit = InputType(type_text), TorqueUnit(unit_text)
    problems = len(reader.problems)
    if type_.native and unit is not TorqueUnit.NEWTON_METRE:
        reader.fail(f'{prefix}.unit', f'applies to a std_msgs torque; {type_.value} is in N*m')
    elif unit is TorqueUnit.PERCENT and not 0.0 < reference <= MAX_REFERENCE_TORQUE_NM:
        reader.fail(f'{prefix}.reference_torque_nm', "unit '%' needs the torque that 100 % "
                    f'stands for, in (0, {MAX_REFERENCE_TORQUE_NM:g}] N m')
    if unit is not TorqueUnit.PERCENT and reference != 0.0:
        reader.fail(f'{prefix}.reference_torque_nm', f"only with {prefix}.unit '%'")
    if len(reader.problems) > problems:
        return None
    return TorqueAdapter(type=type_, unit=unit, reference_torque_nm=reference)


def _gear_table(reader: _Reader, type_: InputType) -> dict[int, int] | None:
    """The table of ``inputs.gear.values`` (None for identity), problems recorded."""
    key = f'{INPUTS_GROUP}.gear.values'
    entries = reader.strings(key)
    if entries == (IDENTITY_TABLE,):
        return None
    if type_.native:
        std_types = ' | '.join(type_.value for type_ in INPUT_TYPES[InputName.GEAR][1:])
        reader.fail(key, f'a table needs a std_msgs code ({INPUTS_GROUP}.gear.type: '
                         f'{std_types}); {type_.value} carries the gear index')
        return None
    low, high = GEAR_CODE_RANGES[type_]
    index_low, index_high = GEAR_INDEX_RANGE
    table: dict[int, int] = {}
    for position, entry in enumerate(entries):
        where = f'{key}[{position}] = {entry!r}'
        code_text, colon, index_text = entry.partition(':')
        try:
            if not colon:
                raise ValueError(entry)
            code, index = _gear_code(code_text), int(index_text.strip())
        except ValueError:
            reader.problems.append(f"{where}: must be 'code:index' with whole numbers, e.g. "
                                   f"'78:0' (or the one entry '{IDENTITY_TABLE}')")
            continue
        if not low <= code <= high:
            reader.problems.append(f'{where}: code {code} does not fit {type_.value} '
                                   f'({low}..{high})')
        elif not index_low <= index <= index_high:
            reader.problems.append(f'{where}: gear index {index} must be in {index_low}..'
                                   f'{index_high} (-1 reverse, 0 neutral, 1.. forward)')
        elif code in table:
            reader.problems.append(f'{where}: code {code} is listed twice')
        else:
            table[code] = index
    return table


def _gear_adapter(reader: _Reader) -> GearAdapter | None:
    type_text = reader.choice(f'{INPUTS_GROUP}.gear.type')
    if type_text is None:
        return None
    type_ = InputType(type_text)
    problems = len(reader.problems)
    table = _gear_table(reader, type_)
    if len(reader.problems) > problems:
        return None
    return GearAdapter(type=type_, table=table)


def _wheel_speed_adapter(reader: _Reader) -> WheelSpeedAdapter | None:
    prefix = f'{INPUTS_GROUP}.wheel_speeds'
    type_text = reader.choice(f'{prefix}.type')
    unit_text = reader.choice(f'{prefix}.unit')
    names = reader.strings(f'{prefix}.joint_names')
    signs = reader.integers(f'{prefix}.signs')
    problems = len(reader.problems)
    wheels = ', '.join(WHEELS)
    if len(names) != len(WHEELS) or len(set(names)) != len(WHEELS) or '' in names:
        reader.fail(f'{prefix}.joint_names', f'must be four different joint names ({wheels})')
    signs_valid = len(signs) == len(WHEELS) and all(sign in (1, -1) for sign in signs)
    if not signs_valid:
        reader.fail(f'{prefix}.signs', f'must be four integers, each 1 or -1 ({wheels})')
    if type_text is None or unit_text is None:
        return None
    type_, unit = InputType(type_text), SpeedUnit(unit_text)
    if type_.native:
        if unit is not SpeedUnit.RADIANS_PER_SECOND:
            reader.fail(f'{prefix}.unit', f'applies to {InputType.JOINT_STATE.value}; '
                                          f'{type_.value} is in rad/s')
        if signs_valid and signs != (1, 1, 1, 1):
            reader.fail(f'{prefix}.signs', f'apply to {InputType.JOINT_STATE.value}; '
                                           f'{type_.value} is positive rolling forward')
    radius = reader.flat.get(_TIRE_RADIUS)
    tire_radius_m = radius if isinstance(radius, float) and radius > 0.0 else None
    if unit in LINEAR_SPEED_UNITS and tire_radius_m is None:
        reader.fail(f'{prefix}.unit', f'a rim speed needs {_TIRE_RADIUS} > 0 (got {radius!r})')
    if len(reader.problems) > problems:
        return None
    return WheelSpeedAdapter(
        type=type_, unit=unit, tire_radius_m=tire_radius_m,
        joint_names=(names[0], names[1], names[2], names[3]),
        signs=(signs[0], signs[1], signs[2], signs[3]))


def inputs_from_flat(flat: Mapping[str, object], *, source: str | None = None) -> InputsConfig:
    """Build the inputs' description from dotted-name parameters.

    Keys outside the ``inputs`` group are ignored, except ``vehicle.tire_radius_m``, which
    linear wheel-speed units divide by; missing keys take their defaults. Raises
    ParameterError (ParameterFileError when ``source`` is given) listing every problem, one
    line each naming the parameter, its value and what is allowed.
    """
    reader = _Reader(flat)
    reader.problems.extend(_unknown_keys(flat))
    topics = _topics(reader)
    torque = _torque_adapter(reader)
    gear = _gear_adapter(reader)
    wheel_speeds = _wheel_speed_adapter(reader)
    if reader.problems or torque is None or gear is None or wheel_speeds is None:
        error_type = ParameterFileError if source else ParameterError
        raise error_type(reader.problems, source=source)
    return InputsConfig(topics=MappingProxyType(topics),
                        adapters=InputAdapters(engine_torque=torque, gear=gear,
                                               wheel_speeds=wheel_speeds))


def load_inputs(path: str | Path, *, node_name: str = DEFAULT_NODE_NAME,
                namespace: str | None = None) -> InputsConfig:
    """Read the ``inputs.*`` parameters a ROS parameter file gives the node.

    Raises ParameterFileError naming the file and listing every problem.
    """
    flat = read_parameter_file(path, node_name=node_name, namespace=namespace)
    return inputs_from_flat(flat, source=str(path))
