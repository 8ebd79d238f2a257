"""The field layout of every message type of ``tract_estimator_msgs``, as data.

Each message is a ``std_msgs/Header`` followed by fixed-size primitive fields (no strings, no
sequences), so its CDR encoding is one struct per frame id (:mod:`tract_estimator.messages.cdr`)
and its fields can be listed once here. ``tests/messages`` checks these layouts against the
installed ``.msg`` definitions field by field, so a change of an interface that is not made here
too fails the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.messages.message_types import StampedMessage, TimeLike
from tract_estimator.messages.stamps import stamp_from_fields
from tract_estimator.messages.topics import (
    ENGINE_TORQUE_TYPE,
    FRICTION_ESTIMATE_TYPE,
    GEAR_STATE_TYPE,
    TORQUE_CAP_TYPE,
    TRACTION_STATE_TYPE,
    WHEEL_LOADS_TYPE,
    WHEEL_SPEEDS_TYPE,
)


class Primitive(StrEnum):
    """A ROS primitive type that the layouts use, with its struct code and CDR alignment."""

    FLOAT64 = 'float64'
    INT8 = 'int8'
    UINT8 = 'uint8'
    BOOL = 'bool'

    @property
    def struct_code(self) -> str:
        """The :mod:`struct` format character of one value."""
        return _STRUCT_CODES[self]

    @property
    def size(self) -> int:
        """Size of one value, which is also its CDR alignment [bytes]."""
        return 8 if self is Primitive.FLOAT64 else 1


_STRUCT_CODES: Final = {Primitive.FLOAT64: 'd', Primitive.INT8: 'b', Primitive.UINT8: 'B',
                 Primitive.BOOL: '?'}


@dataclass(frozen=True, slots=True)
class FieldLayout:
    """One field after the header.

    Attributes:
        name: Field name in the ``.msg`` file.
        primitive: Its type.
        count: 1 for a scalar, N for a fixed-size array ``type[N]``.
    """

    name: str
    primitive: Primitive
    count: int = 1


@dataclass(frozen=True, slots=True)
class MessageLayout:
    """A message type: ``std_msgs/Header header`` then ``fields`` in order.

    Attributes:
        type_name: Full type name, ``pkg/msg/Type``.
        fields: The fields after the header.
    """

    type_name: str
    fields: tuple[FieldLayout, ...]

    def __hash__(self) -> int:
        """The type name's hash (equal layouts have equal names).

        Layouts key the codecs' struct caches on every message; hashing every field each time
        cost more than the packing.
        """
        return hash(self.type_name)


_F: Final = Primitive.FLOAT64
_WHEEL_FIELDS: Final = tuple(FieldLayout(name, _F) for name in
                      ('front_left', 'front_right', 'rear_left', 'rear_right'))

LAYOUTS: Final[dict[str, MessageLayout]] = {layout.type_name: layout for layout in (
    MessageLayout(ENGINE_TORQUE_TYPE, (FieldLayout('torque_nm', _F),)),
    MessageLayout(GEAR_STATE_TYPE, (FieldLayout('gear', Primitive.INT8),)),
    MessageLayout(WHEEL_SPEEDS_TYPE, _WHEEL_FIELDS),
    MessageLayout(WHEEL_LOADS_TYPE, _WHEEL_FIELDS),
    MessageLayout(TRACTION_STATE_TYPE, (
        FieldLayout('drive_force_n', _F), FieldLayout('traction_limit_n', _F),
        FieldLayout('margin', _F), FieldLayout('speed_mps', _F), FieldLayout('accel_mps2', _F),
        FieldLayout('friction_coefficient', _F), FieldLayout('slip_ratio', _F, 4),
        FieldLayout('status', Primitive.UINT8))),
    MessageLayout(TORQUE_CAP_TYPE, (FieldLayout('max_torque_nm', _F),
                                    FieldLayout('active', Primitive.BOOL))),
    MessageLayout(FRICTION_ESTIMATE_TYPE, (
        FieldLayout('friction_coefficient', _F), FieldLayout('friction_std', _F),
        FieldLayout('lower_bound', _F), FieldLayout('utilization', _F),
        FieldLayout('source', Primitive.UINT8))),
)}
"""Every message type of ``tract_estimator_msgs`` by full type name."""


def layout_of(type_name: str) -> MessageLayout | None:
    """The layout of ``pkg/msg/Type`` or ``pkg/Type``; None for a type not listed here."""
    parts = type_name.split('/')
    if len(parts) == 2:
        type_name = f'{parts[0]}/msg/{parts[1]}'
    return LAYOUTS.get(type_name)


def message_values(layout: MessageLayout, message: object) -> tuple[float | int | bool, ...]:
    """The flat field values of a decoded message of ``layout`` (any decoder's object).

    Fields are read by name, so rclpy messages and ``mcap_ros2``'s or rosbags' decoded objects
    all work; a fixed-size array contributes each element. Raises AttributeError or TypeError
    for an object without those fields.
    """
    values: list[float | int | bool] = []
    for field in layout.fields:
        value = getattr(message, field.name)
        if field.count > 1:
            values.extend(value)
        else:
            values.append(value)
    return tuple(values)


def time_ns(stamp: TimeLike) -> int:
    """A ``builtin_interfaces/Time`` (any object with ``sec`` and ``nanosec``) in nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def header_stamp_ns(message: StampedMessage) -> int:
    """The header stamp of a decoded message (any decoder's object) in nanoseconds.

    Raises:
        StampRangeError: The stamp is not a valid ROS Time (a bag's message, refused).
    """
    stamp = message.header.stamp
    return stamp_from_fields(int(stamp.sec), int(stamp.nanosec))


register_pickling(globals())
