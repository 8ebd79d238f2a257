"""Input messages of every supported type -> the estimator's samples.

The estimator's own messages (``tract_estimator_msgs``) are the default; each input may instead
come in a standard type, described by one adapter per input (built from the parameter file's
``inputs.*`` by :mod:`tract_estimator.config.inputs`):

* engine torque: ``std_msgs/msg/Float64`` or ``Float32`` (``data``), in N m or in percent of a
  reference torque;
* gear: ``std_msgs/msg/Int8``, ``Int32`` or ``UInt8`` (``data``), a code that is either the
  gear index itself or looked up in a table (P/R/N/D-style codes);
* wheel speeds: ``sensor_msgs/msg/JointState``, the ``velocity`` of four joints named in
  front_left, front_right, rear_left, rear_right order, each with a sign, in rad/s, rpm, or a
  rim speed (km/h, m/s, mph) divided by the tire radius.

Messages are read by field name only, so rclpy's messages and any bag decoder's objects work
alike; nothing here imports ROS. Stamps: a message with a header keeps its header stamp (the
receipt time when the publisher left it at zero); the std_msgs types have no header and are
stamped with ``receipt_ns``, the node clock when the node receives them and the log time in a
bag. A message that gives no usable sample (a joint missing from a JointState, a gear code not in
the table) becomes an :class:`~tract_estimator.runtime.estimator.InputRejection`, which the
estimator counts like an implausible value; nothing raises on a message's content.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import Any

from tract_estimator.core.units import SpeedUnit, TorqueUnit, radps_per_speed_unit
from tract_estimator.runtime.estimator import (
    GearSample,
    InputName,
    InputRejection,
    TorqueSample,
    WheelSpeedSample,
)


class InputType(StrEnum):
    """Every message type an input can come in, by its full ROS name."""

    ENGINE_TORQUE = 'tract_estimator_msgs/msg/EngineTorque'
    GEAR_STATE = 'tract_estimator_msgs/msg/GearState'
    WHEEL_SPEEDS = 'tract_estimator_msgs/msg/WheelSpeeds'
    JOINT_STATE = 'sensor_msgs/msg/JointState'
    FLOAT64 = 'std_msgs/msg/Float64'
    FLOAT32 = 'std_msgs/msg/Float32'
    INT8 = 'std_msgs/msg/Int8'
    INT32 = 'std_msgs/msg/Int32'
    UINT8 = 'std_msgs/msg/UInt8'

    @property
    def native(self) -> bool:
        """Whether it is one of the estimator's own messages."""
        return self.value.startswith('tract_estimator_msgs/')

    @property
    def stamped(self) -> bool:
        """Whether it has a ``std_msgs/Header``; the others are stamped at receipt."""
        return self.native or self is InputType.JOINT_STATE


INPUT_TYPES: Mapping[InputName, tuple[InputType, ...]] = MappingProxyType({
    InputName.ENGINE_TORQUE: (InputType.ENGINE_TORQUE, InputType.FLOAT64, InputType.FLOAT32),
    InputName.GEAR: (InputType.GEAR_STATE, InputType.INT8, InputType.INT32, InputType.UINT8),
    InputName.WHEEL_SPEEDS: (InputType.WHEEL_SPEEDS, InputType.JOINT_STATE),
})
"""The types each input accepts; the first is its own message, the default."""

GEAR_CODE_RANGES: Mapping[InputType, tuple[int, int]] = MappingProxyType({
    InputType.GEAR_STATE: (-128, 127),
    InputType.INT8: (-128, 127),
    InputType.INT32: (-2**31, 2**31 - 1),
    InputType.UINT8: (0, 255),
})
"""The values a gear message's integer field can hold, by type (closed ranges)."""

GEAR_INDEX_RANGE = (-1, 127)
"""Gear indices: -1 reverse, 0 neutral, 1..127 forward (``GearState.gear`` is an int8)."""

WHEELS = ('front_left', 'front_right', 'rear_left', 'rear_right')
"""The wheels in the order of ``WheelSpeeds`` and of every per-wheel parameter."""

DEFAULT_JOINT_NAMES = ('front_left_wheel_joint', 'front_right_wheel_joint',
                       'rear_left_wheel_joint', 'rear_right_wheel_joint')
"""The wheels' joint names when the parameter file gives none (ros2_control's usual names)."""


def header_stamp_or(message: Any, receipt_ns: int) -> int:
    """The header stamp of ``message`` [ns], or ``receipt_ns`` when it was left at zero."""
    stamp = message.header.stamp
    stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return stamp_ns if stamp_ns != 0 else receipt_ns


def _check_type(name: InputName, type_: InputType) -> None:
    if type_ not in INPUT_TYPES[name]:
        allowed = ' | '.join(INPUT_TYPES[name])
        raise ValueError(f'{name} cannot come as {type_.value}; allowed: {allowed}')


@dataclass(frozen=True, slots=True)
class TorqueAdapter:
    """How an engine-torque message becomes a TorqueSample.

    Attributes:
        type: The message type.
        unit: Unit of a std_msgs value (EngineTorque is in N m by definition).
        reference_torque_nm: The torque 100 % stands for [N m], with unit ``%``.
    """

    type: InputType = InputType.ENGINE_TORQUE
    unit: TorqueUnit = TorqueUnit.NEWTON_METRE
    reference_torque_nm: float = 0.0

    def __post_init__(self) -> None:
        """Refuse a combination no parameter file may produce (ValueError)."""
        _check_type(InputName.ENGINE_TORQUE, self.type)
        if self.type.native and self.unit is not TorqueUnit.NEWTON_METRE:
            raise ValueError(f'{self.type.value} is in N*m, not {self.unit.value}')
        if self.unit is TorqueUnit.PERCENT and not (
                math.isfinite(self.reference_torque_nm) and self.reference_torque_nm > 0.0):
            raise ValueError(f'torque in % needs a reference torque > 0 N m, got '
                             f'{self.reference_torque_nm!r}')

    @property
    def nm_per_unit(self) -> float:
        """Torque [N m] per unit of the message's value."""
        if self.unit is TorqueUnit.PERCENT:
            return self.reference_torque_nm / 100.0
        return 1.0

    def adapt(self, message: Any, receipt_ns: int) -> TorqueSample:
        """The sample of one decoded message received (or logged) at ``receipt_ns`` [ns]."""
        if self.type.native:
            return TorqueSample(stamp_ns=header_stamp_or(message, receipt_ns),
                                torque_nm=float(message.torque_nm))
        return TorqueSample(stamp_ns=receipt_ns, torque_nm=float(message.data) * self.nm_per_unit)


@dataclass(frozen=True, slots=True)
class GearAdapter:
    """How a gear message becomes a GearSample.

    Attributes:
        type: The message type.
        table: Code -> gear index for a std_msgs code; None takes the code as the index.
            GearState carries the index itself and has no table.
    """

    type: InputType = InputType.GEAR_STATE
    table: Mapping[int, int] | None = field(default=None, hash=False)

    def __post_init__(self) -> None:
        """Refuse a combination no parameter file may produce (ValueError)."""
        _check_type(InputName.GEAR, self.type)
        if self.table is None:
            return
        if self.type.native:
            raise ValueError(f'{self.type.value} carries the gear index; it takes no table')
        low, high = GEAR_CODE_RANGES[self.type]
        index_low, index_high = GEAR_INDEX_RANGE
        for code, index in self.table.items():
            if not low <= code <= high:
                raise ValueError(f'gear code {code} does not fit {self.type.value} '
                                 f'({low}..{high})')
            if not index_low <= index <= index_high:
                raise ValueError(f'gear index {index} of code {code}: must be in '
                                 f'{index_low}..{index_high}')
        object.__setattr__(self, 'table', MappingProxyType(dict(self.table)))

    def adapt(self, message: Any, receipt_ns: int) -> GearSample | InputRejection:
        """The sample of one decoded message; a rejection for a code the table lacks."""
        if self.type.native:
            return GearSample(stamp_ns=header_stamp_or(message, receipt_ns),
                              gear=int(message.gear))
        code = int(message.data)
        if self.table is None:
            return GearSample(stamp_ns=receipt_ns, gear=code)
        gear = self.table.get(code)
        if gear is None:
            listed = ', '.join(str(known) for known in sorted(self.table))
            return InputRejection(
                name=InputName.GEAR, stamp_ns=receipt_ns,
                reason=f'gear code {code} is not in inputs.gear.values (codes {listed})')
        return GearSample(stamp_ns=receipt_ns, gear=gear)


@dataclass(frozen=True, slots=True)
class WheelSpeedAdapter:
    """How a wheel-speed message becomes a WheelSpeedSample.

    Attributes:
        type: The message type.
        unit: Unit of a JointState velocity (WheelSpeeds is in rad/s by definition).
        tire_radius_m: Tire radius [m] that turns a rim speed (km/h, m/s, mph) into rad/s.
        joint_names: The JointState joints of front_left, front_right, rear_left, rear_right.
        signs: +1 or -1 per wheel, same order: -1 for a joint that turns negative rolling
            forward (the left wheels of a robot whose joint axes all point one way).
    """

    type: InputType = InputType.WHEEL_SPEEDS
    unit: SpeedUnit = SpeedUnit.RADIANS_PER_SECOND
    tire_radius_m: float | None = None
    joint_names: tuple[str, str, str, str] = DEFAULT_JOINT_NAMES
    signs: tuple[int, int, int, int] = (1, 1, 1, 1)
    _factors: tuple[float, float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Refuse a combination no parameter file may produce (ValueError)."""
        _check_type(InputName.WHEEL_SPEEDS, self.type)
        if self.type.native and (self.unit is not SpeedUnit.RADIANS_PER_SECOND
                                 or self.signs != (1, 1, 1, 1)):
            raise ValueError(f'{self.type.value} is in rad/s, positive rolling forward')
        if len(self.joint_names) != len(WHEELS) or len(set(self.joint_names)) != len(WHEELS):
            raise ValueError(f'joint names {self.joint_names!r}: four different names needed')
        if len(self.signs) != len(WHEELS) or any(sign not in (1, -1) for sign in self.signs):
            raise ValueError(f'signs {self.signs!r}: four of 1 or -1 needed')
        per_unit = radps_per_speed_unit(self.unit, self.tire_radius_m)
        object.__setattr__(self, '_factors', tuple(sign * per_unit for sign in self.signs))

    def adapt(self, message: Any, receipt_ns: int) -> WheelSpeedSample | InputRejection:
        """The sample of one decoded message; a rejection when a joint or velocity is missing."""
        stamp_ns = header_stamp_or(message, receipt_ns)
        if self.type.native:
            return WheelSpeedSample(stamp_ns=stamp_ns, wheel_speeds_radps=(
                float(message.front_left), float(message.front_right),
                float(message.rear_left), float(message.rear_right)))
        names = list(message.name)
        velocity = message.velocity
        speeds: list[float] = []
        for wheel, joint, factor in zip(WHEELS, self.joint_names, self._factors, strict=True):
            try:
                index = names.index(joint)
            except ValueError:
                shown = ', '.join(names) if names else 'none'
                return InputRejection(
                    name=InputName.WHEEL_SPEEDS, stamp_ns=stamp_ns,
                    reason=f'joint {joint!r} ({wheel}, inputs.wheel_speeds.joint_names) is not '
                           f'in the JointState; its joints: {shown}')
            if index >= len(velocity):
                return InputRejection(
                    name=InputName.WHEEL_SPEEDS, stamp_ns=stamp_ns,
                    reason=f'the JointState has {len(velocity)} velocities for '
                           f'{len(names)} joints: none for {joint!r} ({wheel})')
            speeds.append(float(velocity[index]) * factor)
        return WheelSpeedSample(stamp_ns=stamp_ns, wheel_speeds_radps=(
            speeds[0], speeds[1], speeds[2], speeds[3]))


Sample = TorqueSample | GearSample | WheelSpeedSample
"""A runtime sample of any input."""


@dataclass(frozen=True, slots=True)
class InputAdapters:
    """The adapter of each input; the defaults read the estimator's own messages."""

    engine_torque: TorqueAdapter = field(default_factory=TorqueAdapter)
    gear: GearAdapter = field(default_factory=GearAdapter)
    wheel_speeds: WheelSpeedAdapter = field(default_factory=WheelSpeedAdapter)

    def type_of(self, name: InputName) -> InputType:
        """The message type input ``name`` comes in."""
        return self.of(name).type

    def of(self, name: InputName) -> TorqueAdapter | GearAdapter | WheelSpeedAdapter:
        """The adapter of input ``name``."""
        if name is InputName.ENGINE_TORQUE:
            return self.engine_torque
        if name is InputName.GEAR:
            return self.gear
        return self.wheel_speeds

    def adapt(self, name: InputName, message: Any,
              receipt_ns: int) -> Sample | InputRejection:
        """The sample (or rejection) of one decoded message of input ``name``."""
        return self.of(name).adapt(message, receipt_ns)
