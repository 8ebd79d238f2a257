"""CDR encoding of the package's messages, without rclpy, byte for byte what rmw produces.

Little-endian CDR with the 4-byte encapsulation header ``00 01 00 00``; each primitive aligned
to its size counted from the end of that header; padding bytes are zero, so the same values
always give the same bytes. Decoding is left to ``mcap_ros2`` (any schema of the right shape
decodes, whoever wrote it); encoding lives here because the simulator and the replay write
millions of these and a fixed layout needs no schema parsing.

The per-message encoders pack each message with one precompiled struct per type and frame id
(the same bytes as :class:`CdrWriter`, which stays the reference and the general writer), and
:func:`decode_fixed` reads those exact layouts back for the replay's hot path.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Sequence
from dataclasses import dataclass

_ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_NS_PER_S = 1_000_000_000
_HEADER_FIXED_SIZE = 12
"""``int32 sec``, ``uint32 nanosec`` and the frame id's ``uint32`` length [bytes]."""


class CdrWriter:
    """Appends CDR primitives to a buffer, aligning each to its size."""

    __slots__ = ('_buffer',)

    def __init__(self) -> None:
        """Start a message: the encapsulation header only."""
        self._buffer = bytearray(_ENCAPSULATION_LE)

    def _align(self, size: int) -> None:
        offset = (len(self._buffer) - len(_ENCAPSULATION_LE)) % size
        if offset:
            self._buffer.extend(b'\x00' * (size - offset))

    def int8(self, value: int) -> None:
        """Append a signed byte."""
        self._buffer.extend(struct.pack('<b', value))

    def uint8(self, value: int) -> None:
        """Append an unsigned byte (also ``bool``)."""
        self._buffer.extend(struct.pack('<B', value))

    def int32(self, value: int) -> None:
        """Append a signed 32-bit integer."""
        self._align(4)
        self._buffer.extend(struct.pack('<i', value))

    def uint32(self, value: int) -> None:
        """Append an unsigned 32-bit integer."""
        self._align(4)
        self._buffer.extend(struct.pack('<I', value))

    def float64s(self, values: Sequence[float]) -> None:
        """Append consecutive float64 values (fields, or a fixed-size array)."""
        self._align(8)
        self._buffer.extend(struct.pack(f'<{len(values)}d', *values))

    def string(self, value: str) -> None:
        """Append a string: uint32 length including the terminating NUL, bytes, NUL."""
        encoded = value.encode('utf-8')
        self.uint32(len(encoded) + 1)
        self._buffer.extend(encoded)
        self._buffer.append(0)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        """Append a ``std_msgs/Header`` from a stamp in integer nanoseconds."""
        sec, nanosec = divmod(stamp_ns, _NS_PER_S)
        self.int32(sec)
        self.uint32(nanosec)
        self.string(frame_id)

    def bytes(self) -> bytes:
        """The encoded message."""
        return bytes(self._buffer)


def _aligned_after_header(frame_id_size: int, align: int) -> str:
    """Padding after a header whose frame id is ``frame_id_size`` bytes (with its NUL)."""
    return f'{-(_HEADER_FIXED_SIZE + frame_id_size) % align}x' if align > 1 else ''


@functools.lru_cache(maxsize=256)
def _layout(body: str, align: int, frame_id: str) -> tuple[struct.Struct, bytes]:
    """The whole-message struct of a fixed-layout type with this frame id, and its bytes.

    Same bytes as :class:`CdrWriter`: header ``int32 sec, uint32 nanosec, uint32 length``, the
    frame id and its NUL, zero padding to ``align`` (the body's first primitive), the body.
    """
    encoded = frame_id.encode('utf-8')
    size = len(encoded) + 1
    pattern = f'<4siII{size}s{_aligned_after_header(size, align)}{body}'
    return struct.Struct(pattern), encoded


def _pack(body: str, align: int, stamp_ns: int, frame_id: str, *values: float | int) -> bytes:
    layout, encoded = _layout(body, align, frame_id)
    sec, nanosec = divmod(stamp_ns, _NS_PER_S)
    return layout.pack(_ENCAPSULATION_LE, sec, nanosec, len(encoded) + 1, encoded, *values)


def encode_engine_torque(stamp_ns: int, frame_id: str, torque_nm: float) -> bytes:
    """``EngineTorque``: header and transmission-input torque [N m]."""
    return _pack('d', 8, stamp_ns, frame_id, torque_nm)


def encode_gear_state(stamp_ns: int, frame_id: str, gear: int) -> bytes:
    """``GearState``: header and gear index (1..N, 0 neutral, -1 reverse)."""
    return _pack('b', 1, stamp_ns, frame_id, gear)


def encode_wheel_quad(stamp_ns: int, frame_id: str,
                      values: tuple[float, float, float, float]) -> bytes:
    """``WheelSpeeds`` [rad/s] or ``WheelLoads`` [N]: header and four wheel values.

    Both types have the same layout; ``values`` are front_left, front_right, rear_left,
    rear_right.
    """
    return _pack('4d', 8, stamp_ns, frame_id, *values)


def encode_traction_state(stamp_ns: int, frame_id: str, *, drive_force_n: float,
                          traction_limit_n: float, margin: float, speed_mps: float,
                          accel_mps2: float, friction_coefficient: float,
                          slip_ratio: tuple[float, float, float, float], status: int) -> bytes:
    """``TractionState``; see the message for each field's meaning and unit."""
    return _pack('10dB', 8, stamp_ns, frame_id, drive_force_n, traction_limit_n, margin,
                 speed_mps, accel_mps2, friction_coefficient, *slip_ratio, status)


def encode_torque_cap(stamp_ns: int, frame_id: str, max_torque_nm: float,
                      active: bool) -> bytes:
    """``TorqueCap``: header, cap [N m] and whether the measured torque exceeds it."""
    return _pack('dB', 8, stamp_ns, frame_id, max_torque_nm, 1 if active else 0)


@dataclass(frozen=True, slots=True)
class DecodedHeader:
    """The header of a message decoded by :func:`decode_fixed`.

    Attributes:
        stamp_ns: Header stamp [ns] (``sec * 1e9 + nanosec``).
        frame_id: Header frame id.
    """

    stamp_ns: int
    frame_id: str


_BODIES = {'engine_torque': ('d', 8), 'gear_state': ('b', 1), 'wheel_quad': ('4d', 8),
           'traction_state': ('10dB', 8), 'torque_cap': ('dB', 8)}
"""Body struct and alignment of each fixed-layout type, as the encoders above write them."""
_HEAD = struct.Struct('<4siII')


def decode_fixed(kind: str, data: bytes) -> tuple[DecodedHeader, tuple[float | int, ...]] | None:
    """Header and body values of a message of one of our fixed layouts, or None.

    ``kind`` is one of ``engine_torque``, ``gear_state``, ``wheel_quad`` (WheelSpeeds and
    WheelLoads), ``traction_state``, ``torque_cap``. Only the exact little-endian layout the
    encoders write is accepted: None for anything else (another encapsulation, a length that
    does not match, a frame id without its NUL or not UTF-8), so that the caller can hand such
    bytes to a general decoder and keep its behaviour.
    """
    if len(data) < _HEAD.size:
        return None
    encapsulation, sec, nanosec, size = _HEAD.unpack_from(data)
    if encapsulation != _ENCAPSULATION_LE or size < 1:
        return None
    body, align = _BODIES[kind]
    end = _HEAD.size + size
    if end > len(data) or data[end - 1] != 0:
        return None
    start = end + (-(_HEADER_FIXED_SIZE + size) % align)
    layout = _body_struct(body)
    if len(data) != start + layout.size:
        return None
    try:
        frame_id = data[_HEAD.size:end - 1].decode('utf-8')
    except UnicodeDecodeError:
        return None
    return (DecodedHeader(stamp_ns=sec * _NS_PER_S + nanosec, frame_id=frame_id),
            layout.unpack_from(data, start))


@functools.lru_cache(maxsize=8)
def _body_struct(body: str) -> struct.Struct:
    return struct.Struct(f'<{body}')
