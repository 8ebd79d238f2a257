"""Every conversion between ROS messages and the estimator's samples and output records.

Stamps are integer nanoseconds on the estimator side. A publisher that leaves its header stamp
at zero gets the receipt time instead (``receipt_ns``, the node clock: sim time when
``use_sim_time`` is set), so that timeouts still work for such inputs.

The node takes the inputs in the estimator's own types as serialized CDR (:data:`RAW_INPUTS`;
standard types come as rclpy messages, for their adapters): the fixed layouts of
:mod:`tract_estimator.messages.cdr` read them with one ``struct`` call, and bytes those do not
accept (another encapsulation, trailing data, a NUL inside the frame id, a stamp that is not a
ROS Time) go through rclpy's ``deserialize_message`` and the message conversions below, so
that any message rclpy reads gives the same sample. It publishes the outputs' CDR bytes
(:class:`tract_estimator.messages.outputs.OutputEncoder`, the bytes offline replay writes).
The rclpy output messages (:func:`output_messages`) are built from the same table,
:data:`tract_estimator.messages.outputs.OUTPUTS`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header
from tract_estimator_msgs.msg import (
    EngineTorque,
    FrictionEstimate,
    GearState,
    TorqueCap,
    TractionState,
    WheelLoads,
    WheelSpeeds,
)

from tract_estimator.messages.cdr import LayoutCodec, split_stamp
from tract_estimator.messages.layouts import LAYOUTS, message_values, time_ns
from tract_estimator.messages.outputs import OUTPUTS, OutputTopic, record_from_values
from tract_estimator.messages.topics import (
    ENGINE_TORQUE_TYPE,
    FRICTION_ESTIMATE_TYPE,
    GEAR_STATE_TYPE,
    TORQUE_CAP_TYPE,
    TRACTION_STATE_TYPE,
    WHEEL_LOADS_TYPE,
    WHEEL_SPEEDS_TYPE,
)
from tract_estimator.ros.raw_path import decode_gear, decode_torque, decode_wheel_speeds
from tract_estimator.runtime import (
    GearSample,
    InputName,
    OutputRecord,
    TorqueSample,
    WheelSpeedSample,
)

InputMessage = EngineTorque | GearState | WheelSpeeds
"""An input message of the node."""

Sample = TorqueSample | GearSample | WheelSpeedSample
"""A sample of one of the estimator's inputs."""

OutputMessage = WheelLoads | TractionState | TorqueCap | FrictionEstimate
"""An output message of the node."""

INPUT_MESSAGE_TYPES: dict[InputName, type[InputMessage]] = {
    InputName.ENGINE_TORQUE: EngineTorque,
    InputName.GEAR: GearState,
    InputName.WHEEL_SPEEDS: WheelSpeeds,
}
"""The rclpy class of each input, by its (relative) topic name."""

OUTPUT_MESSAGE_TYPES: dict[str, type[OutputMessage]] = {
    TORQUE_CAP_TYPE: TorqueCap,
    TRACTION_STATE_TYPE: TractionState,
    WHEEL_LOADS_TYPE: WheelLoads,
    FRICTION_ESTIMATE_TYPE: FrictionEstimate,
}
"""The rclpy class of each output message type."""


def message_class(type_name: str) -> type[Any]:
    """The rclpy class of a message type ``pkg/msg/Type``.

    Raises ValueError when the type's package is not installed or has no such message.
    """
    package, _, name = type_name.rpartition('/msg/')
    try:
        message_type: type[Any] = getattr(importlib.import_module(f'{package}.msg'), name)
        return message_type
    except (ImportError, AttributeError, ValueError) as err:
        raise ValueError(f'message type {type_name} is not installed ({err})') from err


def time_msg(nanoseconds: int) -> Time:
    """Integer nanoseconds as a ``builtin_interfaces/Time``."""
    sec, nanosec = split_stamp(nanoseconds)
    return Time(sec=sec, nanosec=nanosec)


def sample_stamp_ns(header: Header, receipt_ns: int) -> int:
    """The header stamp [ns], or ``receipt_ns`` when the publisher left it at zero."""
    stamp = time_ns(header.stamp)
    return stamp if stamp != 0 else receipt_ns


def torque_sample(msg: EngineTorque, receipt_ns: int) -> TorqueSample:
    """An EngineTorque message as a TorqueSample."""
    return TorqueSample(stamp_ns=sample_stamp_ns(msg.header, receipt_ns),
                        torque_nm=float(msg.torque_nm))


def gear_sample(msg: GearState, receipt_ns: int) -> GearSample:
    """A GearState message as a GearSample."""
    return GearSample(stamp_ns=sample_stamp_ns(msg.header, receipt_ns), gear=int(msg.gear))


def wheel_speed_sample(msg: WheelSpeeds, receipt_ns: int) -> WheelSpeedSample:
    """A WheelSpeeds message as a WheelSpeedSample."""
    return WheelSpeedSample(
        stamp_ns=sample_stamp_ns(msg.header, receipt_ns),
        wheel_speeds_radps=(float(msg.front_left), float(msg.front_right),
                            float(msg.rear_left), float(msg.rear_right)))


class InputDecodeError(ValueError):
    """Bytes received on an input topic that are not a message of its type."""


@dataclass(frozen=True, slots=True)
class RawInput:
    """How the serialized messages of one input become the estimator's samples.

    Attributes:
        name: The input.
        message_type: Its rclpy message class (what a raw subscription is created with).
        codec: The fixed layout's decoder.
        decode: The sample and frame id from the codec, the bytes and the receipt time [ns];
            None when the fixed layout declines them (compiled: :mod:`raw_path`).
        from_message: The sample from an rclpy message and the receipt time [ns].
    """

    name: InputName
    message_type: type[Any]
    codec: LayoutCodec
    decode: Callable[[LayoutCodec, bytes, int], tuple[Sample, str] | None]
    from_message: Callable[[Any, int], Sample]

    def to_sample(self, data: bytes, receipt_ns: int) -> tuple[Sample, str]:
        """The sample of one serialized message, received at ``receipt_ns`` [ns], and its frame id.

        The fixed layout reads our own publishers' bytes; anything it declines goes through
        rclpy's ``deserialize_message`` (:meth:`deserialized`), so the sample is the one a
        typed subscription would give.

        Raises:
            InputDecodeError: Neither can read ``data`` as a message of this type.
        """
        decoded = self.decode(self.codec, data, receipt_ns)
        if decoded is not None:
            return decoded
        return self.deserialized(data, receipt_ns)

    def deserialized(self, data: bytes, receipt_ns: int) -> tuple[Sample, str]:
        """The sample and frame id of ``data`` read by rclpy's ``deserialize_message``.

        Raises:
            InputDecodeError: rclpy cannot read ``data`` as a message of this type.
        """
        try:
            message = deserialize_message(data, self.message_type)
        except Exception as err:
            raise InputDecodeError(
                f'{self.name}: {len(data)} bytes that are not a '
                f'{self.codec.layout.type_name} message (ignored): {err}') from err
        return self.from_message(message, receipt_ns), message.header.frame_id


RAW_INPUTS: dict[InputName, RawInput] = {
    InputName.ENGINE_TORQUE: RawInput(InputName.ENGINE_TORQUE, EngineTorque,
                                      LayoutCodec(LAYOUTS[ENGINE_TORQUE_TYPE]),
                                      decode_torque, torque_sample),
    InputName.GEAR: RawInput(InputName.GEAR, GearState, LayoutCodec(LAYOUTS[GEAR_STATE_TYPE]),
                             decode_gear, gear_sample),
    InputName.WHEEL_SPEEDS: RawInput(InputName.WHEEL_SPEEDS, WheelSpeeds,
                                     LayoutCodec(LAYOUTS[WHEEL_SPEEDS_TYPE]),
                                     decode_wheel_speeds, wheel_speed_sample),
}
"""Each input of our own message types, taken as serialized CDR."""


def output_message(output: OutputTopic, record: OutputRecord, header: Header) -> OutputMessage:
    """The rclpy message of one output topic for ``record``, with ``header``."""
    fields: dict[str, Any] = {}  # the field table's values: floats, bools, ints, lists
    for field in output.fields:
        value = getattr(record, field.attribute)
        if field.index is not None:
            value = value[field.index]
        elif isinstance(value, tuple):
            value = list(value)
        fields[field.message_field] = value
    return OUTPUT_MESSAGE_TYPES[output.type_name](header=header, **fields)


def output_messages(record: OutputRecord,
                    frame_id: str) -> list[tuple[OutputTopic, OutputMessage]]:
    """Every output message of ``record``, in publishing order, stamped with its stamp.

    The cap is ``inf`` in neutral (no torque reaches the wheels) and the fallback while STALE.
    """
    header = Header(stamp=time_msg(record.stamp_ns), frame_id=frame_id)
    return [(output, output_message(output, record, header)) for output in OUTPUTS]


def record_from_messages(messages: Mapping[str, OutputMessage], *, engine_torque_nm: float,
                         gear: int) -> OutputRecord:
    """The record a node's output messages of one stamp describe, by relative topic name.

    ``engine_torque_nm`` and ``gear`` are not published: the caller gives those it sent.
    """
    values = {output.topic: message_values(output.layout, messages[output.topic])
              for output in OUTPUTS}
    stamp = time_ns(messages[OUTPUTS[0].topic].header.stamp)
    return record_from_values(values, stamp_ns=stamp, engine_torque_nm=engine_torque_nm,
                              gear=gear)
