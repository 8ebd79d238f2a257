"""Decoded bag messages -> runtime samples, and estimator outputs -> CDR messages.

Decoded messages are read by field name only (``header.stamp.sec``, ``torque_nm``, ...), so any
decoder's objects work, as long as the type has the fields of ``interfaces.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import MESSAGE_ENCODING, SCHEMA_ENCODING, BagChannel
from tract_estimator.messages.cdr import (
    decode_fixed,
    encode_torque_cap,
    encode_traction_state,
    encode_wheel_quad,
)
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.errors import MessageDefinitionError
from tract_estimator.runtime import (
    EstimatorOutput,
    GearSample,
    InputName,
    TorqueSample,
    WheelSpeedSample,
)

_NS_PER_S = 1_000_000_000


@dataclass(frozen=True, slots=True)
class InputMessage:
    """One input message ready for the estimator.

    Attributes:
        name: Which input.
        log_time_ns: When the bag recorded it [ns].
        frame_id: Its header's frame id.
        sample: The runtime sample; its stamp is the header stamp, or the log time when the
            publisher left the stamp at zero.
    """

    name: InputName
    log_time_ns: int
    frame_id: str
    sample: TorqueSample | GearSample | WheelSpeedSample


def header_stamp_ns(message: Any) -> int:
    """The header stamp of a decoded message in integer nanoseconds."""
    stamp = message.header.stamp
    return int(stamp.sec) * _NS_PER_S + int(stamp.nanosec)


def wheel_values(message: Any) -> tuple[float, float, float, float]:
    """front_left, front_right, rear_left, rear_right of a WheelSpeeds or WheelLoads message."""
    return (float(message.front_left), float(message.front_right), float(message.rear_left),
            float(message.rear_right))


def to_input(name: InputName, message: Any, log_time_ns: int, *, topic: str) -> InputMessage:
    """Convert a decoded input message; BagError if it lacks a field of ``interfaces.md``."""
    try:
        stamp = header_stamp_ns(message) or log_time_ns
        frame_id = str(message.header.frame_id)
        sample: TorqueSample | GearSample | WheelSpeedSample
        if name is InputName.ENGINE_TORQUE:
            sample = TorqueSample(stamp_ns=stamp, torque_nm=float(message.torque_nm))
        elif name is InputName.GEAR:
            sample = GearSample(stamp_ns=stamp, gear=int(message.gear))
        else:
            sample = WheelSpeedSample(stamp_ns=stamp, wheel_speeds_radps=wheel_values(message))
    except (AttributeError, TypeError, ValueError) as err:
        raise BagError(f'topic {topic}: message at log time {log_time_ns} ns lacks the fields '
                       f'of {name} in interfaces.md ({err})') from err
    return InputMessage(name=name, log_time_ns=log_time_ns, frame_id=frame_id, sample=sample)


FIXED_LAYOUTS = {
    'tract_estimator_msgs/EngineTorque': 'engine_torque',
    'tract_estimator_msgs/GearState': 'gear_state',
    'tract_estimator_msgs/WheelSpeeds': 'wheel_quad',
    'tract_estimator_msgs/WheelLoads': 'wheel_quad',
    'tract_estimator_msgs/TractionState': 'traction_state',
}
"""Types :func:`tract_estimator.messages.cdr.decode_fixed` reads, by short type name."""


def fixed_layout(channel: BagChannel, short_type: str) -> str | None:
    """The ``decode_fixed`` kind of ``channel`` when its schema is our installed definition.

    Only then is the layout known without parsing the schema; any other schema (another
    writer's text, an older version) returns None and is decoded by ``mcap_ros2``.
    """
    kind = FIXED_LAYOUTS.get(short_type)
    if kind is None or channel.message_encoding != MESSAGE_ENCODING or (
            channel.schema_encoding != SCHEMA_ENCODING):
        return None
    try:
        definition = message_definition(short_type)
    except MessageDefinitionError:
        return None
    return kind if channel.schema_data == definition.text.encode('utf-8') else None


def input_from_cdr(name: InputName, kind: str, data: bytes,
                   log_time_ns: int) -> InputMessage | None:
    """Like :func:`to_input` on the decoded message, straight from CDR of ``kind``.

    None when the bytes are not exactly that layout (the caller then decodes them in full).
    """
    decoded = decode_fixed(kind, data)
    if decoded is None:
        return None
    header, values = decoded
    stamp = header.stamp_ns or log_time_ns
    sample: TorqueSample | GearSample | WheelSpeedSample
    if name is InputName.ENGINE_TORQUE:
        sample = TorqueSample(stamp_ns=stamp, torque_nm=float(values[0]))
    elif name is InputName.GEAR:
        sample = GearSample(stamp_ns=stamp, gear=int(values[0]))
    else:
        sample = WheelSpeedSample(stamp_ns=stamp, wheel_speeds_radps=(
            float(values[0]), float(values[1]), float(values[2]), float(values[3])))
    return InputMessage(name=name, log_time_ns=log_time_ns, frame_id=header.frame_id,
                        sample=sample)


@dataclass(frozen=True, slots=True)
class OutputMessages:
    """The three encoded outputs of one wheel-speed sample."""

    wheel_loads: bytes
    traction_state: bytes
    torque_cap: bytes


def encode_outputs(output: EstimatorOutput, frame_id: str) -> OutputMessages:
    """CDR messages for one estimator output, stamped with its wheel-speed stamp."""
    estimate = output.estimate
    stamp = output.stamp_ns
    return OutputMessages(
        wheel_loads=encode_wheel_quad(stamp, frame_id, estimate.loads.as_tuple()),
        traction_state=encode_traction_state(
            stamp, frame_id, drive_force_n=estimate.drive_force_n,
            traction_limit_n=estimate.limit.force_n, margin=estimate.margin,
            speed_mps=estimate.speed_mps, accel_mps2=estimate.accel_mps2,
            friction_coefficient=output.friction_coefficient,
            slip_ratio=estimate.slip_ratio, status=int(output.status)),
        torque_cap=encode_torque_cap(stamp, frame_id, output.torque_cap_nm, output.cap_active),
    )
