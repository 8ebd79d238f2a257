"""CDR encoding and decoding of the package's messages, without rclpy, byte for byte as rmw.

Little-endian CDR with the 4-byte encapsulation header ``00 01 00 00``; each primitive aligned
to its size counted from the end of that header; padding bytes are written as zero, so the
same values always give the same bytes. Every message of ``tract_estimator_msgs`` is a header
followed by fixed-size fields (:mod:`tract_estimator.messages.layouts`), so one precompiled
struct per type and frame id encodes it whole (:class:`LayoutCodec`), and :func:`decode` reads
exactly that layout back, whatever the padding holds and with the trailing padding rmw adds.
Messages of any other shape (another writer's schema or encapsulation) are left to a general
decoder: ``mcap_ros2`` offline, rclpy's ``deserialize_message`` in the node.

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
from collections.abc import Callable, Sequence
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
_HEAD_SIZE: Final = _HEAD.size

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


_NOT_DECODED: Final = (-1, '', ())
"""What :meth:`LayoutCodec.decoded` gives for bytes not of its layout."""
_INT32_LIMIT: Final = 1 << 31
"""The smallest uint32 whose bits are a negative int32."""


def _u32(data: bytes, offset: int) -> int:
    """The little-endian uint32 at ``offset`` of ``data``."""
    return (data[offset] | data[offset + 1] << 8 | data[offset + 2] << 16
            | data[offset + 3] << 24)


def _stamp_ns(sec: int, nanosec: int) -> int:
    """``sec * 1e9 + nanosec`` [ns] for ``0 <= sec < 2**31``.

    ``sec`` multiplied in two parts: compiled, a product stays on C integers only while both
    factors are below 2**30, which the seconds of a stamp since 2004 are not (the whole
    product went through the interpreter's integers, about 0.1 us a message).
    """
    return ((sec >> 15) * _NS_PER_S << 15) + (sec & 0x7FFF) * _NS_PER_S + nanosec


def _bytes_at(data: bytes, offset: int, expected: bytes, size: int) -> bool:
    """Whether the ``size`` bytes of ``data`` at ``offset`` are ``expected``."""
    return len(expected) == size and all(data[offset + index] == expected[index]
                                         for index in range(size))


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    """A stamp in integer nanoseconds as ``builtin_interfaces/Time`` ``(sec, nanosec)``."""
    return divmod(stamp_ns, _NS_PER_S)


_CACHE_SIZE: Final = 64
"""Frame ids (encoding) and frame id lengths (decoding) one :class:`LayoutCodec` keeps
precompiled structs for; a stream of ever new ones empties the cache rather than grow it."""


class LayoutCodec:
    """The encoder and decoder of one layout, with its structs precompiled per frame id.

    :func:`encode` and :func:`decode` use one of these per layout; the node keeps one per
    input and output so that a message costs a dictionary lookup and one ``struct`` call.

    Args:
        layout: The message type.
    """

    def __init__(self, layout: MessageLayout) -> None:
        """No struct is compiled before the first message that needs it."""
        self.layout = layout
        self._packers: dict[str, tuple[struct.Struct, bytes, int]] = {}
        self._bodies: dict[int, tuple[Callable[[bytes, int], tuple[Value, ...]], int, int]] = {}
        """Per frame id length: the body struct's ``unpack_from``, where the body starts and
        where it ends."""
        self._last_frame: tuple[bytes, str] = (b'', '')
        """The frame id of the last message decoded, as bytes and as text."""
        self._last_size = -1
        """The frame id size of the last message decoded (its body's entry below, kept apart:
        no dictionary lookup while the frame id keeps its length)."""
        self._last_unpack: Callable[[bytes, int], tuple[Value, ...]] = _HEAD.unpack_from
        self._last_start = 0
        self._last_exact = 0

    def encode(self, stamp_ns: int, frame_id: str, values: Sequence[Value], *,
               check_stamp: bool = True) -> bytes:
        """One message: header from ``stamp_ns`` [ns] and ``frame_id``, then ``values``.

        Args:
            stamp_ns: Header stamp [ns].
            frame_id: Header frame id.
            values: The field values, flat, in layout order.
            check_stamp: Refuse a stamp that is not a valid ROS Time. False writes
                ``divmod(stamp_ns, 1e9)`` as rclpy's ``Time(sec, nanosec)`` would take it (a
                stamp before 1970 has a negative ``sec``); one ``sec`` beyond int32 still
                raises ``struct.error``.

        Raises:
            StampRangeError: ``check_stamp`` and ``stamp_ns`` is not a valid ROS Time.
        """
        packer, encoded, size = self.message_packer(frame_id)
        sec, nanosec = stamp_fields(stamp_ns) if check_stamp else divmod(stamp_ns, _NS_PER_S)
        return packer.pack(ENCAPSULATION_LE, sec, nanosec, size, encoded, *values)

    def message_packer(self, frame_id: str) -> tuple[struct.Struct, bytes, int]:
        """The whole-message struct for ``frame_id``, its UTF-8 bytes and their size with NUL.

        A message is ``packer.pack(ENCAPSULATION_LE, sec, nanosec, size, frame_id_bytes,
        *values)``: what :meth:`encode` does, for callers that pack several messages of one
        stamp (:class:`~tract_estimator.messages.outputs.OutputEncoder`).
        """
        entry = self._packers.get(frame_id)
        if entry is None:
            if len(self._packers) >= _CACHE_SIZE:
                self._packers.clear()
            packer, encoded = _message_struct(self.layout, frame_id)
            entry = self._packers[frame_id] = (packer, encoded, len(encoded) + 1)
        return entry

    def decode_fields(self, data: bytes, *, values: bool = True, start: int = 0,
                      end: int = -1) -> tuple[int, str, tuple[Value, ...]] | None:
        """Stamp [ns], frame id and flat field values of one message; None if not this layout.

        The message is ``data[start:end]`` (``end`` -1: to the end of ``data``), read where it
        lies, so that a message inside a larger buffer (an MCAP chunk's records) is not copied
        out first. ``values`` False checks the bytes alike and gives ``()`` for the values,
        unread (any bytes of the right length are some values of the layout).

        Accepted: little-endian plain CDR (``00 01``) of exactly this layout, any content in
        the alignment padding, and after the last field up to three bytes that pad the message
        to a multiple of 4 (what rmw_fastrtps delivers), or as many as the encapsulation
        options announce (XTypes 1.3, 7.6.3.1.2). None for anything else: another
        encapsulation, a length that does not match, a frame id without its NUL or not UTF-8,
        a stamp that is not a valid ROS Time, so that the caller can hand such bytes to a
        general decoder (and keep its behaviour and its error message). A NUL inside the frame
        id is kept (``mcap_ros2`` keeps it; rclpy cuts the frame id there).
        """
        decoded = self.decoded(data, values=values, start=start, end=end)
        return None if decoded[0] < 0 else decoded

    def decoded(self, data: bytes, *, values: bool = True, start: int = 0,
                end: int = -1) -> tuple[int, str, tuple[Value, ...]]:
        """:meth:`decode_fields`, with ``(-1, '', ())`` for bytes not of this layout.

        A tuple that is never None: the compiled module returns it in C values (no tuple
        object and no integer object for the stamp), for callers that decode every message.
        """
        if end < 0:
            end = len(data)
        length = end - start
        if (start < 0 or end > len(data) or length < _HEAD_SIZE or data[start] != 0
                or data[start + 1] != 1 or data[start + 2] != 0):
            return _NOT_DECODED
        # The header's three uint32 read byte by byte (compiled: no struct call, no tuple),
        # what _HEAD.unpack_from gives; ``int32 sec`` is negative when its top bit is set.
        sec = _u32(data, start + 4)
        nanosec = _u32(data, start + 8)
        size = _u32(data, start + 12)
        if sec >= _INT32_LIMIT or nanosec >= _NS_PER_S:
            return _NOT_DECODED
        if size == self._last_size:
            unpack, body_start, exact = self._last_unpack, self._last_start, self._last_exact
        else:
            body = self._bodies.get(size)
            if body is None:
                if size < 1 or _HEAD_SIZE + size > length:
                    return _NOT_DECODED
                if len(self._bodies) >= _CACHE_SIZE:
                    self._bodies.clear()
                body_struct, body_start = _body_struct(self.layout, size)
                body = self._bodies[size] = (body_struct.unpack_from, body_start,
                                             body_start + body_struct.size)
            unpack, body_start, exact = body
            self._last_size = size
            self._last_unpack, self._last_start, self._last_exact = unpack, body_start, exact
        padding = length - exact
        options = data[start + 3]
        if not (padding == options if options else
                padding == 0 or (0 < padding < 4 and length % 4 == 0)):
            return _NOT_DECODED
        if data[start + body_start - 1] != 0:
            return _NOT_DECODED
        known, frame_id = self._last_frame
        if not _bytes_at(data, start + _HEAD_SIZE, known, size - 1):
            # Another frame id than the previous message's: decode it (once per change).
            encoded = data[start + _HEAD_SIZE:start + body_start - 1]
            try:
                frame_id = encoded.decode('utf-8')
            except UnicodeDecodeError:
                return _NOT_DECODED
            self._last_frame = (encoded, frame_id)
        return (_stamp_ns(sec, nanosec), frame_id,
                unpack(data, start + body_start) if values else ())

    def decode(self, data: bytes) -> tuple[DecodedHeader, tuple[Value, ...]] | None:
        """Header and flat field values of one message, or None (see :meth:`decode_fields`)."""
        decoded = self.decode_fields(data)
        if decoded is None:
            return None
        stamp_ns, frame_id, values = decoded
        return DecodedHeader(stamp_ns=stamp_ns, frame_id=frame_id), values


@functools.cache
def codec(layout: MessageLayout) -> LayoutCodec:
    """The shared :class:`LayoutCodec` of ``layout``."""
    return LayoutCodec(layout)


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
    return codec(layout).encode(stamp_ns, frame_id, values)


def decode(layout: MessageLayout, data: bytes) -> tuple[DecodedHeader, tuple[Value, ...]] | None:
    """Header and flat field values of a message of ``layout``, or None.

    Only the little-endian layout :func:`encode` writes is accepted, with any padding content
    and the trailing padding rmw adds (:meth:`LayoutCodec.decode_fields`): None for anything
    else (a stamp that is not a valid ROS Time included), so that the caller can hand such
    bytes to a general decoder and keep its behaviour (and its error message).
    """
    return codec(layout).decode(data)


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
