"""Every message survives CDR serialization with each field intact."""

from __future__ import annotations

from typing import Any

import pytest
import tract_estimator_msgs.msg
from rclpy.serialization import deserialize_message, serialize_message

from tests.msgs.interface_table import (
    MESSAGE_CONSTANTS,
    MESSAGE_FIELDS,
    message_with_every_field_set,
)


def _plain(value: Any) -> Any:
    """Return a field value in a form that ``==`` compares whole (arrays become lists)."""
    return value.tolist() if hasattr(value, 'tolist') else value


@pytest.mark.parametrize('message', sorted(MESSAGE_FIELDS))
def test_sample_sets_every_field(message: str) -> None:
    """The samples used below leave no field at its default value."""
    default = getattr(tract_estimator_msgs.msg, message)()
    sample = message_with_every_field_set(message)
    for field, _ in MESSAGE_FIELDS[message]:
        assert _plain(getattr(sample, field)) != _plain(getattr(default, field)), field


@pytest.mark.parametrize('message', sorted(MESSAGE_FIELDS))
def test_round_trip_keeps_every_field(message: str) -> None:
    """Serializing and deserializing gives back every field, header included."""
    sample = message_with_every_field_set(message)
    decoded = deserialize_message(serialize_message(sample), type(sample))
    for field, _ in MESSAGE_FIELDS[message]:
        assert _plain(getattr(decoded, field)) == _plain(getattr(sample, field)), field
    assert decoded.header.stamp.sec == sample.header.stamp.sec
    assert decoded.header.stamp.nanosec == sample.header.stamp.nanosec
    assert decoded.header.frame_id == sample.header.frame_id
    assert decoded == sample


@pytest.mark.parametrize(
    ('message', 'field', 'constant'),
    [
        ('GearState', 'gear', 'NEUTRAL'),
        ('GearState', 'gear', 'REVERSE'),
        ('TractionState', 'status', 'STATUS_OK'),
        ('TractionState', 'status', 'STATUS_STALE'),
        ('TractionState', 'status', 'STATUS_INVALID'),
    ],
)
def test_round_trip_keeps_constant_values(message: str, field: str, constant: str) -> None:
    """A field set to one of its message's constants decodes to that constant."""
    cls = getattr(tract_estimator_msgs.msg, message)
    value = MESSAGE_CONSTANTS[message][constant]
    decoded = deserialize_message(serialize_message(cls(**{field: value})), cls)
    assert getattr(decoded, field) == getattr(cls, constant) == value
