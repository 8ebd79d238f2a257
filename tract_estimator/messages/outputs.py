"""The estimator's output topics, field by field: the one table every output is derived from.

:data:`OUTPUTS` says, for each output topic, which attribute of
:class:`~tract_estimator.runtime.outputs.OutputRecord` each message field carries and under
which CSV column it appears. From it come the CDR bytes of the outputs (:func:`encode_outputs`,
used by offline replay, the simulator's and the prototype's bags), the record back from a live
node's messages (:func:`record_from_values`), the node's rclpy messages
(:mod:`tract_estimator.ros.conversions`), the CSV columns and the plots
(:mod:`tract_estimator.replay.tables`). A new output field is one line here (and one in the
``.msg`` file and :mod:`tract_estimator.messages.layouts`); the topic's written-out message
function (``_DIRECT_MESSAGES``, what the encoder uses per record) must then follow, or the
encoder falls back to the table's getters (``tests/messages/test_outputs.py`` fails until it
does).
"""

from __future__ import annotations

import operator
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.friction import FrictionSource
from tract_estimator.messages.cdr import ENCAPSULATION_LE, LayoutCodec, Value
from tract_estimator.messages.layouts import LAYOUTS, MessageLayout
from tract_estimator.messages.stamps import MAX_STAMP_NS, NS_PER_S, stamp_fields
from tract_estimator.messages.topics import (
    FRICTION_ESTIMATE_TYPE,
    TORQUE_CAP_TYPE,
    TRACTION_STATE_TYPE,
    WHEEL_LOADS_TYPE,
)
from tract_estimator.runtime.outputs import OutputRecord, Status

WHEEL_NAMES: Final = ('front_left', 'front_right', 'rear_left', 'rear_right')
"""Wheel order of every per-wheel value (as :data:`tract_estimator.core.loads.WHEEL_NAMES`)."""


@dataclass(frozen=True, slots=True)
class OutputField:
    """One message field of an output topic and the record attribute it carries.

    Attributes:
        message_field: Field name in the message.
        attribute: :class:`OutputRecord` attribute.
        index: Element of a per-wheel attribute for a scalar field (``front_left`` is
            ``wheel_loads_n[0]``); None when the field is the whole attribute (a scalar, or
            a fixed-size array such as ``slip_ratio``).
        columns: CSV column names, one per value the field has.
    """

    message_field: str
    attribute: str
    index: int | None
    columns: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class OutputTopic:
    """One output topic of the estimator.

    Attributes:
        topic: Relative topic name.
        type_name: Message type, ``pkg/msg/Type``.
        fields: The message's fields in layout order.
        record_columns: Record attributes that are not in the message but are shown beside
            it in this topic's CSV table (the torque and gear the cap was computed for).
    """

    topic: str
    type_name: str
    fields: tuple[OutputField, ...]
    record_columns: tuple[str, ...] = ()

    @property
    def layout(self) -> MessageLayout:
        """The message's layout."""
        return LAYOUTS[self.type_name]

    @property
    def columns(self) -> tuple[str, ...]:
        """The CSV columns of this topic's table: record columns, then the message's."""
        return (*self.record_columns,
                *(column for field in self.fields for column in field.columns))

    def values(self, record: OutputRecord) -> tuple[Value, ...]:
        """The message's field values for ``record``, flat in layout order."""
        flat: list[Value] = []
        for field in self.fields:
            value = getattr(record, field.attribute)
            if field.index is not None:
                flat.append(value[field.index])
            elif isinstance(value, tuple):
                flat.extend(value)
            else:
                flat.append(value)
        return tuple(flat)


def _wheel_fields(attribute: str, unit: str) -> tuple[OutputField, ...]:
    return tuple(OutputField(wheel, attribute, index, (f'{wheel}_{unit}',))
                 for index, wheel in enumerate(WHEEL_NAMES))


def _scalar(name: str) -> OutputField:
    return OutputField(name, name, None, (name,))


TORQUE_CAP: Final = OutputTopic('torque_cap', TORQUE_CAP_TYPE, (
    OutputField('max_torque_nm', 'torque_cap_nm', None, ('max_torque_nm',)),
    OutputField('active', 'cap_active', None, ('active',)),
), record_columns=('engine_torque_nm', 'gear'))
TRACTION_STATE: Final = OutputTopic('traction_state', TRACTION_STATE_TYPE, (
    _scalar('drive_force_n'), _scalar('traction_limit_n'), _scalar('margin'),
    _scalar('speed_mps'), _scalar('accel_mps2'), _scalar('friction_coefficient'),
    OutputField('slip_ratio', 'slip_ratio', None,
                tuple(f'slip_ratio_{wheel}' for wheel in WHEEL_NAMES)),
    _scalar('status'),
))
WHEEL_LOADS: Final = OutputTopic('wheel_loads', WHEEL_LOADS_TYPE,
                                 _wheel_fields('wheel_loads_n', 'n'))
FRICTION_ESTIMATE: Final = OutputTopic('friction_estimate', FRICTION_ESTIMATE_TYPE, (
    _scalar('friction_coefficient'), _scalar('friction_std'),
    OutputField('lower_bound', 'friction_lower_bound', None, ('lower_bound',)),
    OutputField('utilization', 'friction_utilization', None, ('utilization',)),
    OutputField('source', 'friction_source', None, ('source',)),
))

OUTPUTS: Final[tuple[OutputTopic, ...]] = (TORQUE_CAP, TRACTION_STATE, WHEEL_LOADS,
                                           FRICTION_ESTIMATE)
"""Every output topic, in the order the node publishes them (the cap first: it is what a
torque controller waits for)."""


def message_columns(type_name: str) -> tuple[str, ...]:
    """CSV columns of a message of one of our types, as an output topic of that type names them.

    Truth topics (``truth/wheel_loads``) share their tables' columns with the outputs of the
    same type; a type no output has is named by its fields (arrays by field and wheel).
    """
    for output in OUTPUTS:
        if output.type_name == type_name:
            return tuple(column for field in output.fields for column in field.columns)
    columns: list[str] = []
    for field in LAYOUTS[type_name].fields:
        if field.count == len(WHEEL_NAMES):
            columns.extend(f'{field.name}_{wheel}' for wheel in WHEEL_NAMES)
        elif field.count > 1:
            columns.extend(f'{field.name}_{index}' for index in range(field.count))
        else:
            columns.append(field.name)
    return tuple(columns)


_Part = Callable[[OutputRecord], tuple[Value, ...]]


def _slice_of(getter: _Part, start: int, stop: int) -> _Part:
    def elements(record: OutputRecord) -> tuple[Value, ...]:
        return getter(record)[start:stop]
    return elements


def _parts(output: OutputTopic) -> tuple[_Part, ...]:
    """Getters that give ``output``'s flat values in order when their tuples are joined.

    Consecutive scalar fields become one ``attrgetter`` of several names, the elements of a
    per-wheel attribute that follow each other one slice of it, an array field the attribute
    itself: :meth:`OutputTopic.values` in a few C calls instead of a loop over the fields.
    """
    pieces: list[tuple[str, str, int, int]] = []  # kind, attribute, first index, last index
    for field, layout_field in zip(output.fields, output.layout.fields, strict=True):
        if field.index is not None:
            previous = pieces[-1] if pieces else None
            if (previous is not None and previous[:2] == ('slice', field.attribute)
                    and previous[3] == field.index - 1):
                pieces[-1] = ('slice', field.attribute, previous[2], field.index)
            else:
                pieces.append(('slice', field.attribute, field.index, field.index))
        elif layout_field.count > 1:
            pieces.append(('array', field.attribute, 0, 0))
        else:
            pieces.append(('scalar', field.attribute, 0, 0))
    parts: list[_Part] = []
    scalars: list[str] = []

    def close_scalars() -> None:
        if len(scalars) > 1:
            parts.append(operator.attrgetter(*scalars))
        elif scalars:
            single = operator.attrgetter(scalars[0])
            parts.append(lambda record: (single(record),))
        scalars.clear()

    for kind, attribute, first, last in pieces:
        if kind == 'scalar':
            scalars.append(attribute)
            continue
        close_scalars()
        getter = operator.attrgetter(attribute)
        parts.append(getter if kind == 'array' else _slice_of(getter, first, last + 1))
    close_scalars()
    return tuple(parts)


_MAX_STAMP_NS: Final = MAX_STAMP_NS
_NS_PER_S: Final = NS_PER_S
# (Constants of the compiled module: messages.stamps is plain Python, whose names the compiled
# code would look up per record.)
_Pack = Callable[..., bytes]
_Message = Callable[[_Pack, object, object, int, bytes, OutputRecord], bytes]
"""A topic's whole message: ``(pack, sec, nanosec, frame id size, frame id bytes, record)``,
with ``pack`` the message struct's packer for that frame id. The stamp's ``sec`` and
``nanosec`` are integers made objects once per record (typed ``object``, the compiled
functions hand them to ``pack`` as they are, instead of making new ones for each topic)."""


def _torque_cap_message(pack: _Pack, sec: object, nanosec: object, size: int, frame: bytes,
                        record: OutputRecord) -> bytes:
    return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, record.torque_cap_nm,
                record.cap_active)


def _traction_state_message(pack: _Pack, sec: object, nanosec: object, size: int, frame: bytes,
                            record: OutputRecord) -> bytes:
    slip = record.slip_ratio
    return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, record.drive_force_n,
                record.traction_limit_n, record.margin, record.speed_mps, record.accel_mps2,
                record.friction_coefficient, slip[0], slip[1], slip[2], slip[3], record.status)


def _wheel_loads_message(pack: _Pack, sec: object, nanosec: object, size: int, frame: bytes,
                         record: OutputRecord) -> bytes:
    loads = record.wheel_loads_n
    return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, loads[0], loads[1], loads[2],
                loads[3])


def _friction_estimate_message(pack: _Pack, sec: object, nanosec: object, size: int, frame: bytes,
                               record: OutputRecord) -> bytes:
    return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, record.friction_coefficient,
                record.friction_std, record.friction_lower_bound, record.friction_utilization,
                record.friction_source)


_DIRECT_MESSAGES: Final[dict[str, _Message]] = {
    TORQUE_CAP.topic: _torque_cap_message,
    TRACTION_STATE.topic: _traction_state_message,
    WHEEL_LOADS.topic: _wheel_loads_message,
    FRICTION_ESTIMATE.topic: _friction_estimate_message,
}
"""Each topic's message written out: the record's attributes read and packed in one call,
without a tuple of values and a call with ``*values``. Used only where they give the bytes of
the table's values on a probe record (:func:`_agrees`), so the table stays what says which field
carries what."""


def _probe_record() -> OutputRecord:
    """A record whose every published value differs from every other (types included)."""
    return OutputRecord(
        stamp_ns=1, status=Status.INVALID, wheel_loads_n=(0.125, 1.125, 2.125, 3.125),
        drive_force_n=4.125, traction_limit_n=5.125, margin=6.125, speed_mps=7.125,
        accel_mps2=8.125, friction_coefficient=9.125, slip_ratio=(10.125, 11.125, 12.125,
                                                                   13.125),
        torque_cap_nm=14.125, cap_active=False, engine_torque_nm=15.125, gear=3,
        friction_std=16.125, friction_lower_bound=17.125, friction_utilization=18.125,
        friction_source=FrictionSource.LOWER_BOUND)


_PROBE_FRAME: Final = 'probe'


def _agrees(message: _Message, output: OutputTopic) -> bool:
    """Whether ``message`` gives the bytes of ``output``'s table values (on the probe record)."""
    layout_codec = LayoutCodec(output.layout)
    record = _probe_record()
    packer, frame, size = layout_codec.message_packer(_PROBE_FRAME)
    sec, nanosec = record.stamp_ns // _NS_PER_S, record.stamp_ns % _NS_PER_S
    try:
        got = message(packer.pack, sec, nanosec, size, frame, record)
    except (AttributeError, IndexError, TypeError, struct.error):
        return False
    return got == layout_codec.encode(record.stamp_ns, _PROBE_FRAME, output.values(record))


_AGREED: Final[dict[OutputTopic, _Message | None]] = {}
""":func:`direct_message` of each topic asked about (the probe encodes, once per topic)."""


def direct_message(output: OutputTopic) -> _Message | None:
    """The written-out message function of ``output``, if there is one and it agrees."""
    if output in _AGREED:
        return _AGREED[output]
    message = _DIRECT_MESSAGES.get(output.topic)
    agreed = message if message is not None and _agrees(message, output) else None
    _AGREED[output] = agreed
    return agreed


_FramePlan = tuple[tuple[_Pack, bytes, int, _Message | None, tuple[_Part, ...]], ...]
"""Per topic: the whole-message ``struct`` packer for one frame id, the frame id's bytes,
their size with the NUL, and the topic's written-out message function, or else its getters."""
_FRAME_CACHE_SIZE: Final = 64
"""Frame ids an :class:`OutputEncoder` keeps plans for (as the codecs' struct caches)."""


class _StandardPlan:
    """The packers of the topics of :data:`OUTPUTS` for one frame id, in that order.

    With the frame id's bytes and their size with the NUL (the same for every topic).
    """

    __slots__ = ('frame', 'friction_estimate', 'size', 'torque_cap', 'traction_state',
                 'wheel_loads')

    def __init__(self, torque_cap: _Pack, traction_state: _Pack, wheel_loads: _Pack,
                 friction_estimate: _Pack, frame: bytes, size: int) -> None:
        self.torque_cap = torque_cap
        self.traction_state = traction_state
        self.wheel_loads = wheel_loads
        self.friction_estimate = friction_estimate
        self.frame = frame
        self.size = size


class OutputEncoder:
    """The CDR bytes of every output topic for one record, in :data:`OUTPUTS` order.

    The same bytes as :func:`~tract_estimator.messages.cdr.encode` of each topic's
    :meth:`OutputTopic.values` (``tests/messages/test_outputs.py``), with the getters and
    structs precompiled: what the node, offline replay and :func:`encode_outputs` use per
    record. The stamp is split (and checked) once per record, the structs of all topics are
    found with one lookup of the frame id, and each topic's message comes from its written-out
    function (:func:`direct_message`) where it agrees with the table; for the topics of
    :data:`OUTPUTS` that all agree, in that order, the four are called directly.

    Args:
        outputs: The topics, in publishing order.
        check_stamps: Refuse a stamp that is not a valid ROS Time (StampRangeError), as
            :func:`~tract_estimator.messages.cdr.encode` does. False writes it as rclpy's
            messages would (:meth:`~tract_estimator.messages.cdr.LayoutCodec.encode`): the
            node, which publishes what the stamp of its input makes of it.
    """

    __slots__ = ('_check_stamps', '_codecs', '_frames', '_messages', '_parts', '_standard',
                 '_standard_plans', 'outputs')

    def __init__(self, outputs: Sequence[OutputTopic] = OUTPUTS, *,
                 check_stamps: bool = True) -> None:
        """Precompile each topic's getters; structs come with the first frame id."""
        self.outputs = tuple(outputs)
        self._check_stamps = check_stamps
        self._codecs = tuple(LayoutCodec(output.layout) for output in self.outputs)
        self._messages = tuple(direct_message(output) for output in self.outputs)
        self._parts = tuple(_parts(output) for output in self.outputs)
        self._frames: dict[str, _FramePlan] = {}
        self._standard = self.outputs == OUTPUTS and all(
            message is _DIRECT_MESSAGES[output.topic]
            for message, output in zip(self._messages, self.outputs, strict=True))
        """The topics of OUTPUTS, each with its written-out function (called directly)."""
        self._standard_plans: dict[str, _StandardPlan] = {}

    def _standard_plan(self, frame_id: str) -> _StandardPlan:
        """:meth:`_plan` of the topics of OUTPUTS as a :class:`_StandardPlan`."""
        plan = self._standard_plans.get(frame_id)
        if plan is None:
            if len(self._standard_plans) >= _FRAME_CACHE_SIZE:
                self._standard_plans.clear()
            cap, state, loads, friction = self._plan(frame_id)
            plan = self._standard_plans[frame_id] = _StandardPlan(
                cap[0], state[0], loads[0], friction[0], frame=cap[1], size=cap[2])
        return plan

    def _plan(self, frame_id: str) -> _FramePlan:
        """Each topic's packer for ``frame_id``, made once per frame id."""
        plan = self._frames.get(frame_id)
        if plan is None:
            if len(self._frames) >= _FRAME_CACHE_SIZE:
                self._frames.clear()
            entries = []
            for codec, message, parts in zip(self._codecs, self._messages, self._parts,
                                             strict=True):
                packer, encoded, size = codec.message_packer(frame_id)
                entries.append((packer.pack, encoded, size, message, parts))
            plan = self._frames[frame_id] = tuple(entries)
        return plan

    def encode(self, record: OutputRecord, frame_id: str) -> list[bytes]:
        """Each topic's message for ``record``, stamped with its stamp and ``frame_id``.

        Raises:
            StampRangeError: With ``check_stamps``, the record's stamp is not a ROS Time.
        """
        sec, nanosec = self._stamp(record)
        if self._standard:
            plan = self._standard_plan(frame_id)
            frame, size = plan.frame, plan.size
            return [_torque_cap_message(plan.torque_cap, sec, nanosec, size, frame, record),
                    _traction_state_message(plan.traction_state, sec, nanosec, size, frame,
                                            record),
                    _wheel_loads_message(plan.wheel_loads, sec, nanosec, size, frame, record),
                    _friction_estimate_message(plan.friction_estimate, sec, nanosec, size,
                                               frame, record)]
        return [_pack_entry(entry, sec, nanosec, record) for entry in self._plan(frame_id)]

    def encode_into(self, record: OutputRecord, frame_id: str,
                    sinks: Sequence[Callable[[bytes], object]]) -> None:
        """Each topic's message, as :meth:`encode` gives it, handed to its sink in order.

        Each message is encoded just before it is handed on: the node publishes the cap
        (the first topic) before it encodes the others. The stamp is split and the frame id
        looked up once for all of them.

        Raises:
            StampRangeError: With ``check_stamps``, the record's stamp is not a ROS Time.
            ValueError: Not one sink per topic.
        """
        sec, nanosec = self._stamp(record)
        for entry, sink in zip(self._plan(frame_id), sinks, strict=True):
            sink(_pack_entry(entry, sec, nanosec, record))

    def _stamp(self, record: OutputRecord) -> tuple[object, object]:
        stamp = record.stamp_ns
        if self._check_stamps and not 0 <= stamp <= _MAX_STAMP_NS:
            stamp_fields(stamp)  # raises StampRangeError, saying why
        # divmod's, in compiled code; made objects once, for every topic's pack.
        sec: object = stamp // _NS_PER_S
        nanosec: object = stamp % _NS_PER_S
        return sec, nanosec


def _pack_entry(entry: tuple[_Pack, bytes, int, _Message | None, tuple[_Part, ...]],
                sec: object, nanosec: object, record: OutputRecord) -> bytes:
    """One topic's message from its plan entry.

    The entry: packer, frame id, its size, and the written-out function or else the getters.
    """
    pack, frame, size, message, parts = entry
    if message is not None:
        return message(pack, sec, nanosec, size, frame, record)
    values: list[Value] = []
    for part in parts:
        values.extend(part(record))
    return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, *values)


_ENCODER = OutputEncoder()
_TOPICS = tuple(output.topic for output in OUTPUTS)


def encode_outputs(record: OutputRecord, frame_id: str) -> dict[str, bytes]:
    """The CDR message of every output topic for ``record``, by relative topic name.

    Each is stamped with the record's stamp and ``frame_id`` (that of the wheel speeds).
    """
    return dict(zip(_TOPICS, _ENCODER.encode(record, frame_id), strict=True))


_CONVERTERS: Final[dict[str, Callable[[Value], Any]]] = {
    'status': lambda value: Status(int(value)),
    'cap_active': bool,
    'friction_source': lambda value: FrictionSource(int(value)),
}
"""How a decoded value becomes its record attribute, where not by ``float``."""


def record_from_values(values: Mapping[str, Sequence[Value]], *, stamp_ns: int,
                       engine_torque_nm: float, gear: int) -> OutputRecord:
    """The record that a set of output messages describes.

    Args:
        values: Each output topic's flat field values (as
            :func:`~tract_estimator.messages.cdr.decode` gives them), by relative topic name.
        stamp_ns: Their common stamp [ns].
        engine_torque_nm: The torque the estimate used (not published: the sender's) [N m].
        gear: The gear the estimate used (likewise).
    """
    attributes: dict[str, Any] = {'stamp_ns': stamp_ns, 'engine_torque_nm': engine_torque_nm,
                                  'gear': gear}
    wheels: dict[str, list[float]] = {}
    for output in OUTPUTS:
        flat = values[output.topic]
        position = 0
        for field in output.fields:
            width = len(field.columns)
            if field.index is not None:
                wheels.setdefault(field.attribute, [0.0] * len(WHEEL_NAMES))[field.index] = (
                    float(flat[position]))
            elif width > 1:
                attributes[field.attribute] = tuple(
                    float(value) for value in flat[position:position + width])
            else:
                convert = _CONVERTERS.get(field.attribute, float)
                attributes[field.attribute] = convert(flat[position])
            position += width
    attributes.update((name, tuple(quad)) for name, quad in wheels.items())
    return OutputRecord(**attributes)


register_pickling(globals())
