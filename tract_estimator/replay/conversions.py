"""Bag messages -> runtime samples: decoded by any decoder, or straight from our CDR layouts.

Decoded messages are read by field name only (``header.stamp.sec``, ``torque_nm``, ...), so any
decoder's objects work, as long as the type has the fields of ``docs/interfaces.md``, or of the
standard type the parameter file names for the input (``inputs.<input>.type``), which the
adapters of :mod:`tract_estimator.runtime.adapters` convert. A message without a header (the
std_msgs types) is stamped with its log time, as the node stamps it with its receipt time; our
own messages with our own schema take the straight CDR path (:func:`input_from_cdr`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import MESSAGE_ENCODING, SCHEMA_ENCODING, BagChannel
from tract_estimator.compiled import register_pickling
from tract_estimator.messages.cdr import LayoutCodec, Value, codec
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.errors import MessageDefinitionError
from tract_estimator.messages.layouts import (
    MessageLayout,
    header_stamp_ns,
    layout_of,
)
from tract_estimator.messages.stamps import MAX_STAMP_NS, StampRangeError, stamp_fields
from tract_estimator.runtime import (
    GearSample,
    InputName,
    InputRejection,
    TorqueSample,
    WheelSpeedSample,
)
from tract_estimator.runtime.adapters import InputAdapters


@dataclass(slots=True)
class InputMessage:
    """One input message ready for the estimator.

    Attributes:
        name: Which input.
        log_time_ns: When the bag recorded it [ns].
        frame_id: Its header's frame id ('' for a type without a header).
        sample: The runtime sample; its stamp is the header stamp, or the log time when the
            publisher left the stamp at zero or the type has no header. A rejection when the
            message gives no usable sample (a joint missing, a gear code not in the table).
    """

    name: Final[InputName]
    log_time_ns: Final[int]
    frame_id: Final[str]
    sample: Final[TorqueSample | GearSample | WheelSpeedSample | InputRejection]

    def __init__(self, name: InputName, log_time_ns: int, frame_id: str,
                 sample: TorqueSample | GearSample | WheelSpeedSample | InputRejection,
                 ) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.name = name
        self.log_time_ns = log_time_ns
        self.frame_id = frame_id
        self.sample = sample


_NATIVE = InputAdapters()
_ENGINE_TORQUE: Final = InputName.ENGINE_TORQUE
_GEAR: Final = InputName.GEAR
"""Enum members as constants of the compiled module (attributes of a class of plain Python,
looked up at each use otherwise)."""
_MAX_STAMP_NS: Final = MAX_STAMP_NS
"""A constant of the compiled module (messages.stamps is plain Python)."""


def to_input(name: InputName, message: Any, log_time_ns: int, *, topic: str,
             adapters: InputAdapters = _NATIVE) -> InputMessage:
    """Convert a decoded input message of the type ``adapters`` give the input.

    Raises BagError if it lacks a field of that type (``docs/interfaces.md`` for our own
    types): a foreign schema may still lack a field, which is checked here rather than trusted.
    Also a BagError when its stamp (or the log time standing in for a zero or missing stamp) is
    not a valid ROS Time: the outputs carry it.
    """
    adapter = adapters.of(name)
    try:
        if adapter.type.stamped:
            header_stamp_ns(message)  # a header stamp that is no ROS Time is refused
        sample = adapter.adapt(message, log_time_ns)
        stamp_fields(sample.stamp_ns)
        frame_id = str(message.header.frame_id) if adapter.type.stamped else ''
    except StampRangeError as err:
        raise BagError(f'topic {topic}: message at log time {log_time_ns} ns: {err}') from err
    except (AttributeError, TypeError, ValueError) as err:
        where = 'in docs/interfaces.md' if adapter.type.native else f'of {adapter.type.value}'
        raise BagError(f'topic {topic}: message at log time {log_time_ns} ns lacks the fields '
                       f'of {name} {where} ({err})') from err
    return InputMessage(name=name, log_time_ns=log_time_ns, frame_id=frame_id, sample=sample)


def fixed_layout(channel: BagChannel) -> MessageLayout | None:
    """The layout of ``channel``'s type when its schema is our installed definition.

    Only then are its bytes known to be that layout without parsing the schema; any other
    schema (another writer's text, an older version) returns None and is decoded by
    ``mcap_ros2``.
    """
    layout = layout_of(channel.type_name)
    if layout is None or channel.message_encoding != MESSAGE_ENCODING or (
            channel.schema_encoding != SCHEMA_ENCODING):
        return None
    try:
        definition = message_definition(layout.type_name)
    except MessageDefinitionError:
        return None
    return layout if channel.schema_data == definition.text.encode('utf-8') else None


def sample_from_values(name: InputName, stamp_ns: int,
                       values: tuple[Value, ...]) -> TorqueSample | GearSample | WheelSpeedSample:
    """The runtime sample of input ``name`` from its message's flat field values."""
    if name is _ENGINE_TORQUE:
        return TorqueSample(stamp_ns=stamp_ns, torque_nm=_as_float(values[0]))
    if name is _GEAR:
        return GearSample(stamp_ns=stamp_ns, gear=int(values[0]))
    return WheelSpeedSample(stamp_ns=stamp_ns, wheel_speeds_radps=(
        _as_float(values[0]), _as_float(values[1]), _as_float(values[2]),
        _as_float(values[3])))


def _as_float(value: Value) -> float:
    """``float(value)``; a float as it is (the compiled module calls float() generically)."""
    return value if isinstance(value, float) else float(value)


def input_from_cdr(name: InputName, layout: MessageLayout, data: bytes,
                   log_time_ns: int) -> InputMessage | None:
    """Like :func:`to_input` on the decoded message, straight from CDR of ``layout``.

    None when the bytes are not exactly that layout (the caller then decodes them in full).
    """
    return input_from_codec(name, codec(layout), data, log_time_ns)


def input_from_codec(name: InputName, layout_codec: LayoutCodec, data: bytes,
                     log_time_ns: int, *, start: int = 0, end: int = -1) -> InputMessage | None:
    """:func:`input_from_cdr` with the layout's codec at hand (what a replay keeps per channel).

    The message is ``data[start:end]`` (``end`` -1: to the end), read where it lies. None when
    the bytes are not exactly that layout (the caller then decodes them in full).
    """
    stamp_ns, frame_id, values = layout_codec.decoded(data, start=start, end=end)
    if stamp_ns < 0:
        return None
    stamp = stamp_ns or log_time_ns
    if stamp > _MAX_STAMP_NS:  # a log time past 2038 for a zero stamp: to_input says so
        return None
    return InputMessage(name=name, log_time_ns=log_time_ns, frame_id=frame_id,
                        sample=sample_from_values(name, stamp, values))


register_pickling(globals())
