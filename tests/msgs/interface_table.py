"""The messages and topics of tract_estimator_msgs as docs/interfaces.md lists them.

Other software depends on these names and types, and recorded bags carry them: the tests
compare the generated message classes and the installed definitions against this table.
Field types are written as in the ``.msg`` files.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import tract_estimator_msgs.msg
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

MESSAGE_FIELDS: dict[str, tuple[tuple[str, str], ...]] = {
    'EngineTorque': (
        ('header', 'std_msgs/Header'),
        ('torque_nm', 'float64'),
    ),
    'GearState': (
        ('header', 'std_msgs/Header'),
        ('gear', 'int8'),
    ),
    'WheelSpeeds': (
        ('header', 'std_msgs/Header'),
        ('front_left', 'float64'),
        ('front_right', 'float64'),
        ('rear_left', 'float64'),
        ('rear_right', 'float64'),
    ),
    'WheelLoads': (
        ('header', 'std_msgs/Header'),
        ('front_left', 'float64'),
        ('front_right', 'float64'),
        ('rear_left', 'float64'),
        ('rear_right', 'float64'),
    ),
    'TractionState': (
        ('header', 'std_msgs/Header'),
        ('drive_force_n', 'float64'),
        ('traction_limit_n', 'float64'),
        ('margin', 'float64'),
        ('speed_mps', 'float64'),
        ('accel_mps2', 'float64'),
        ('friction_coefficient', 'float64'),
        ('slip_ratio', 'float64[4]'),
        ('status', 'uint8'),
    ),
    'TorqueCap': (
        ('header', 'std_msgs/Header'),
        ('max_torque_nm', 'float64'),
        ('active', 'bool'),
    ),
    'FrictionEstimate': (
        ('header', 'std_msgs/Header'),
        ('friction_coefficient', 'float64'),
        ('friction_std', 'float64'),
        ('lower_bound', 'float64'),
        ('utilization', 'float64'),
        ('source', 'uint8'),
    ),
}

MESSAGE_CONSTANTS: dict[str, dict[str, int]] = {
    'GearState': {'NEUTRAL': 0, 'REVERSE': -1},
    'TractionState': {'STATUS_OK': 0, 'STATUS_STALE': 1, 'STATUS_INVALID': 2},
    'FrictionEstimate': {'SOURCE_PRIOR': 0, 'SOURCE_LOWER_BOUND': 1, 'SOURCE_PEAK': 2},
}

# Three input messages must keep decoding from recorded bags: no fields may be added to them.
INPUT_MESSAGES = ('EngineTorque', 'GearState', 'WheelSpeeds')


@dataclass(frozen=True)
class Topic:
    """One topic of the node, as docs/interfaces.md lists it.

    Attributes:
        name: Relative topic name, so that a namespace or a remap moves it.
        message: Name of the message type in tract_estimator_msgs.
        direction: ``in`` for what the node subscribes to, ``out`` for what it publishes.
        qos: ``sensor_data`` (best effort) for inputs, ``reliable_last_1`` (reliable, keep
            last 1) for outputs.
    """

    name: str
    message: str
    direction: Literal['in', 'out']
    qos: Literal['sensor_data', 'reliable_last_1']


TOPICS = (
    Topic('engine_torque', 'EngineTorque', 'in', 'sensor_data'),
    Topic('gear', 'GearState', 'in', 'sensor_data'),
    Topic('wheel_speeds', 'WheelSpeeds', 'in', 'sensor_data'),
    Topic('wheel_loads', 'WheelLoads', 'out', 'reliable_last_1'),
    Topic('traction_state', 'TractionState', 'out', 'reliable_last_1'),
    Topic('torque_cap', 'TorqueCap', 'out', 'reliable_last_1'),
    Topic('friction_estimate', 'FrictionEstimate', 'out', 'reliable_last_1'),
)

# How rosidl's Python classes spell the .msg types (``get_fields_and_field_types()``).
_PYTHON_TYPE_NAMES = {'float64': 'double', 'bool': 'boolean'}


def rosidl_type_name(msg_type: str) -> str:
    """Return the type name that generated Python classes report for a ``.msg`` type.

    Args:
        msg_type: A field type as written in a ``.msg`` file, e.g. ``float64[4]``.

    Returns:
        The same type as ``get_fields_and_field_types()`` spells it, e.g. ``double[4]``.
    """
    base, bracket, size = msg_type.partition('[')
    return _PYTHON_TYPE_NAMES.get(base, base) + bracket + size


def message_with_every_field_set(message: str) -> Any:
    """Build a message whose every field, down to the header, differs from its default.

    The values differ from field to field too, so that a swapped pair would show.

    Args:
        message: Name of the message type in tract_estimator_msgs.

    Returns:
        An instance of ``tract_estimator_msgs.msg.<message>``.
    """
    msg = getattr(tract_estimator_msgs.msg, message)()
    for index, (field, msg_type) in enumerate(MESSAGE_FIELDS[message], start=1):
        setattr(msg, field, _sample_value(msg_type, index))
    return msg


def _sample_value(msg_type: str, index: int) -> Any:
    """Return a non-default value of a ``.msg`` type, different for each field index."""
    if msg_type == 'std_msgs/Header':
        stamp = Time(sec=1_700_000_000 + index, nanosec=123_456_789)
        return Header(stamp=stamp, frame_id=f'base_link_{index}')
    if msg_type == 'float64':
        return -1000.0 * index - 0.375
    if msg_type == 'float64[4]':
        return [index + 0.125 * wheel for wheel in range(1, 5)]
    if msg_type == 'int8':
        return -100 - index
    if msg_type == 'uint8':
        return 200 + index
    if msg_type == 'bool':
        return True
    raise ValueError(f'no sample value for field type {msg_type!r}')
