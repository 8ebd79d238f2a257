"""CDR encoding of the package's messages, without rclpy, byte for byte what rmw produces.

Little-endian CDR with the 4-byte encapsulation header ``00 01 00 00``; each primitive aligned
to its size counted from the end of that header; padding bytes are zero, so the same values
always give the same bytes. Decoding is left to ``mcap_ros2`` (any schema of the right shape
decodes, whoever wrote it); encoding lives here because the simulator and the replay write
millions of these and a fixed layout needs no schema parsing.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

_ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_NS_PER_S = 1_000_000_000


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


def encode_engine_torque(stamp_ns: int, frame_id: str, torque_nm: float) -> bytes:
    """``EngineTorque``: header and transmission-input torque [N m]."""
    writer = CdrWriter()
    writer.header(stamp_ns, frame_id)
    writer.float64s((torque_nm,))
    return writer.bytes()


def encode_gear_state(stamp_ns: int, frame_id: str, gear: int) -> bytes:
    """``GearState``: header and gear index (1..N, 0 neutral, -1 reverse)."""
    writer = CdrWriter()
    writer.header(stamp_ns, frame_id)
    writer.int8(gear)
    return writer.bytes()


def encode_wheel_quad(stamp_ns: int, frame_id: str,
                      values: tuple[float, float, float, float]) -> bytes:
    """``WheelSpeeds`` [rad/s] or ``WheelLoads`` [N]: header and four wheel values.

    Both types have the same layout; ``values`` are front_left, front_right, rear_left,
    rear_right.
    """
    writer = CdrWriter()
    writer.header(stamp_ns, frame_id)
    writer.float64s(values)
    return writer.bytes()


def encode_traction_state(stamp_ns: int, frame_id: str, *, drive_force_n: float,
                          traction_limit_n: float, margin: float, speed_mps: float,
                          accel_mps2: float, friction_coefficient: float,
                          slip_ratio: tuple[float, float, float, float], status: int) -> bytes:
    """``TractionState``; see the message for each field's meaning and unit."""
    writer = CdrWriter()
    writer.header(stamp_ns, frame_id)
    writer.float64s((drive_force_n, traction_limit_n, margin, speed_mps, accel_mps2,
                     friction_coefficient, *slip_ratio))
    writer.uint8(status)
    return writer.bytes()


def encode_torque_cap(stamp_ns: int, frame_id: str, max_torque_nm: float,
                      active: bool) -> bytes:
    """``TorqueCap``: header, cap [N m] and whether the measured torque exceeds it."""
    writer = CdrWriter()
    writer.header(stamp_ns, frame_id)
    writer.float64s((max_torque_nm,))
    writer.uint8(1 if active else 0)
    return writer.bytes()
