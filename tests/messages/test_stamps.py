"""Stamps: the range of a ROS Time, refused outside it, never wrapped."""

from __future__ import annotations

import struct
from collections.abc import Callable

import pytest

from tract_estimator.messages.cdr import (
    decode,
    encode,
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.messages.layouts import LAYOUTS
from tract_estimator.messages.stamps import (
    MAX_STAMP_NS,
    StampRangeError,
    stamp_fields,
    stamp_from_fields,
)
from tract_estimator.messages.topics import TORQUE_CAP_TYPE, WHEEL_SPEEDS_TYPE


def with_stamp(data: bytes, sec: int, nanosec: int) -> bytes:
    """A message's CDR bytes with the header stamp replaced (any values, valid or not)."""
    return data[:4] + struct.pack('<iI', sec, nanosec) + data[12:]


def test_range_ends_at_2038() -> None:
    """The latest stamp is int32 seconds plus 999999999 ns; both ends round-trip."""
    assert MAX_STAMP_NS == 2_147_483_647_999_999_999
    assert stamp_fields(MAX_STAMP_NS) == (2_147_483_647, 999_999_999)
    assert stamp_fields(0) == (0, 0)
    assert stamp_from_fields(2_147_483_647, 999_999_999) == MAX_STAMP_NS


@pytest.mark.parametrize(('sec', 'nanosec'), [(2_147_483_647, 4_294_967_295), (0, 1_000_000_000),
                                              (-1, 0), (-2_147_483_648, 300)])
def test_invalid_fields_are_refused(sec: int, nanosec: int) -> None:
    """A nanosec of 1e9 or more, or a negative time, is not a ROS Time."""
    with pytest.raises(StampRangeError, match='is not a ROS Time'):
        stamp_from_fields(sec, nanosec)


@pytest.mark.parametrize('stamp_ns', [MAX_STAMP_NS + 1, -1, 2**64 - 1])
def test_encoders_refuse_instead_of_wrapping(stamp_ns: int) -> None:
    """A stamp past 2038 or negative raises StampRangeError in every encoder (no wrap)."""
    encoders: list[Callable[[], bytes]] = [
        lambda: encode_engine_torque(stamp_ns, 'b', 1.0),
        lambda: encode_gear_state(stamp_ns, 'b', 1),
        lambda: encode_wheel_quad(stamp_ns, 'b', (1.0,) * 4),
        lambda: encode(LAYOUTS[TORQUE_CAP_TYPE], stamp_ns, 'b', (1.0, False))]
    for encoder in encoders:
        with pytest.raises(StampRangeError, match='outside what a ROS Time holds'):
            encoder()


def test_decode_leaves_an_invalid_stamp_to_the_general_path() -> None:
    """The fixed-layout decode returns None for nanosec beyond 1e9 or a negative sec."""
    layout = LAYOUTS[WHEEL_SPEEDS_TYPE]
    valid = encode_wheel_quad(5, 'b', (1.0,) * 4)
    assert decode(layout, valid) is not None
    assert decode(layout, with_stamp(valid, 2_147_483_647, 4_294_967_295)) is None
    assert decode(layout, with_stamp(valid, -1, 0)) is None
