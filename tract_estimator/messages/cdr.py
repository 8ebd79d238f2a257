"""CDR encoding and decoding of the package's messages, without rclpy, byte for byte as rmw.

Little-endian CDR with the 4-byte encapsulation header ``00 01 00 00``; each primitive aligned
to its size counted from the end of that header; padding bytes are zero, so the same values
always give the same bytes. Every message of ``tract_estimator_msgs`` is a header followed by
fixed-size fields (:mod:`tract_estimator.messages.layouts`), so one precompiled struct per type
and frame id encodes it whole, and :func:`decode` reads exactly that layout back. Messages of
any other shape (another writer's schema) are left to ``mcap_ros2``.

Values are flat tuples in layout order, a fixed-size array contributing each element: a
``TractionState`` is ``(drive_force_n, traction_limit_n, margin, speed_mps, accel_mps2,
friction_coefficient, slip fl, fr, rl, rr, status)``. ``tests/messages/test_cdr.py`` checks the
bytes against rclpy's serialisation and ``mcap_ros2``'s decoder.

:func:`encode` refuses a stamp that is not a valid ROS Time
(:mod:`tract_estimator.messages.stamps`) with StampRangeError rather than wrap it, and
:func:`decode` leaves such a stamp to the general decoder (None).
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.messages.layouts import LAYOUTS, MessageLayout
from tract_estimator.messages.stamps import stamp_fields
from tract_estimator.messages.topics import ENGINE_TORQUE_TYPE, GEAR_STATE_TYPE, WHEEL_SPEEDS_TYPE

ENCAPSULATION_LE: Final = b'\x00\x01\x00\x00'
"""CDR encapsulation header: little-endian plain CDR."""
_NS_PER_S: Final = 1_000_000_000
_HEADER_FIXED_SIZE: Final = 12
"""``int32 sec``, ``uint32 nanosec`` and the frame id's ``uint32`` length [bytes]."""
_HEAD: Final = struct.Struct('<4siII')

Value = float | int | bool
"""One primitive value of a message."""


@dataclass(slots=True)
class DecodedHeader:
    """The header of a message decoded by :func:`decode`.

    Attributes:
        stamp_ns: Header stamp [ns] (``sec * 1e9 + nanosec``).
        frame_id: Header frame id.
    """

    stamp_ns: Final[int]
    frame_id: Final[str]

    def __init__(self, stamp_ns: int, frame_id: str) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.stamp_ns = stamp_ns
        self.frame_id = frame_id


def _body_pattern(layout: MessageLayout, offset: int) -> str:
    """Struct codes of the fields, with the zero padding CDR puts before each.

    ``offset`` is where the body starts, counted from the end of the encapsulation header.
    """
    pattern = []
    for field in layout.fields:
        size = field.primitive.size
        padding = -offset % size
        if padding:
            pattern.append(f'{padding}x')
            offset += padding
        pattern.append(f'{field.count}{field.primitive.struct_code}')
        offset += size * field.count
    return ''.join(pattern)


@functools.lru_cache(maxsize=256)
def _message_struct(layout: MessageLayout, frame_id: str) -> tuple[struct.Struct, bytes]:
    """The whole-message struct of ``layout`` with this frame id, and the frame id's bytes.

    Header ``int32 sec, uint32 nanosec, uint32 length``, the frame id and its NUL, then the
    fields with their padding.
    """
    encoded = frame_id.encode('utf-8')
    size = len(encoded) + 1
    body = _body_pattern(layout, _HEADER_FIXED_SIZE + size)
    return struct.Struct(f'<4siII{size}s{body}'), encoded


@functools.lru_cache(maxsize=64)
def _body_struct(layout: MessageLayout, frame_id_size: int) -> tuple[struct.Struct, int]:
    """The body struct after a frame id of ``frame_id_size`` bytes (NUL included).

    Also where the body starts in the message [bytes from the start of the data].
    """
    start = _HEAD.size + frame_id_size
    body = _body_pattern(layout, _HEADER_FIXED_SIZE + frame_id_size)
    return struct.Struct(f'<{body}'), start


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    """A stamp in integer nanoseconds as ``builtin_interfaces/Time`` ``(sec, nanosec)``."""
    return divmod(stamp_ns, _NS_PER_S)


def encode(layout: MessageLayout, stamp_ns: int, frame_id: str,
           values: Sequence[Value]) -> bytes:
    """One message of ``layout``: header from ``stamp_ns`` [ns] and ``frame_id``, then values.

    Args:
        layout: The message type.
        stamp_ns: Header stamp [ns].
        frame_id: Header frame id.
        values: The field values, flat, in layout order.

    Raises:
        StampRangeError: ``stamp_ns`` is not a valid ROS Time (it is never wrapped).
    """
    packer, encoded = _message_struct(layout, frame_id)
    sec, nanosec = stamp_fields(stamp_ns)
    return packer.pack(ENCAPSULATION_LE, sec, nanosec, len(encoded) + 1, encoded, *values)


def decode(layout: MessageLayout, data: bytes) -> tuple[DecodedHeader, tuple[Value, ...]] | None:
    """Header and flat field values of a message of ``layout``, or None.

    Only the exact little-endian layout :func:`encode` writes is accepted: None for anything
    else (another encapsulation, a length that does not match, a frame id without its NUL or
    not UTF-8, a stamp that is not a valid ROS Time), so that the caller can hand such bytes
    to a general decoder and keep its behaviour (and its error message).
    """
    if len(data) < _HEAD.size:
        return None
    encapsulation, sec, nanosec, size = _HEAD.unpack_from(data)
    if encapsulation != ENCAPSULATION_LE or size < 1 or sec < 0 or nanosec >= _NS_PER_S:
        return None
    end = _HEAD.size + size
    if end > len(data) or data[end - 1] != 0:
        return None
    body, start = _body_struct(layout, size)
    if len(data) != start + body.size:
        return None
    try:
        frame_id = data[_HEAD.size:end - 1].decode('utf-8')
    except UnicodeDecodeError:
        return None
    return (DecodedHeader(stamp_ns=sec * _NS_PER_S + nanosec, frame_id=frame_id),
            body.unpack_from(data, start))


def encode_engine_torque(stamp_ns: int, frame_id: str, torque_nm: float) -> bytes:
    """``EngineTorque``: header and transmission-input torque [N m]."""
    return encode(LAYOUTS[ENGINE_TORQUE_TYPE], stamp_ns, frame_id, (torque_nm,))


def encode_gear_state(stamp_ns: int, frame_id: str, gear: int) -> bytes:
    """``GearState``: header and gear index (1..N, 0 neutral, -1 reverse)."""
    return encode(LAYOUTS[GEAR_STATE_TYPE], stamp_ns, frame_id, (gear,))


def encode_wheel_quad(stamp_ns: int, frame_id: str,
                      values: tuple[float, float, float, float]) -> bytes:
    """``WheelSpeeds`` [rad/s] or ``WheelLoads`` [N]: header and four wheel values.

    Both types have the same layout; ``values`` are front_left, front_right, rear_left,
    rear_right.
    """
    return encode(LAYOUTS[WHEEL_SPEEDS_TYPE], stamp_ns, frame_id, values)


register_pickling(globals())
