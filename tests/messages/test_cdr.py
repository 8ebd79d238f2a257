"""CDR encoding of the package's messages against mcap_ros2's decoder and rclpy."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from tract_estimator.messages.cdr import (
    LayoutCodec,
    decode,
    encode,
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.layouts import LAYOUTS

STAMP_NS = 1_700_000_012_345_678_901


def _decode(type_name: str, data: bytes) -> Any:
    """Decoded by mcap_ros2, whose objects have the fields of the schema (any type)."""
    definition = message_definition(type_name)
    schema = Schema(id=1, name=definition.type_name, encoding='ros2msg',
                    data=definition.text.encode())
    decoder = DecoderFactory().decoder_for('cdr', schema)
    assert decoder is not None
    return decoder(data)


CASES = [
    ('tract_estimator_msgs/msg/EngineTorque', encode_engine_torque(STAMP_NS, 'base', -12.5),
     {'torque_nm': -12.5}),
    ('tract_estimator_msgs/msg/GearState', encode_gear_state(STAMP_NS, 'base', -1),
     {'gear': -1}),
    ('tract_estimator_msgs/msg/WheelSpeeds',
     encode_wheel_quad(STAMP_NS, 'base', (1.0, 2.0, 3.0, 4.0)),
     {'front_left': 1.0, 'rear_right': 4.0}),
    ('tract_estimator_msgs/msg/TorqueCap',
     encode(LAYOUTS['tract_estimator_msgs/msg/TorqueCap'], STAMP_NS, 'base', (math.inf, True)),
     {'max_torque_nm': math.inf, 'active': True}),
    ('tract_estimator_msgs/msg/TractionState',
     encode(LAYOUTS['tract_estimator_msgs/msg/TractionState'], STAMP_NS, 'base',
            (1.0, 2.0, 0.5, 3.0, 4.0, 0.8, 0.1, 0.2, 0.3, 0.4, 2)),
     {'drive_force_n': 1.0, 'margin': 0.5, 'friction_coefficient': 0.8,
      'slip_ratio': [0.1, 0.2, 0.3, 0.4], 'status': 2}),
]


@pytest.mark.parametrize(('type_name', 'data', 'fields'), CASES,
                         ids=[case[0].rsplit('/', 1)[1] for case in CASES])
def test_mcap_ros2_decodes_what_we_encode(type_name: str, data: bytes,
                                          fields: dict[str, object]) -> None:
    """Every field and the header stamp survive a round trip through mcap_ros2."""
    message = _decode(type_name, data)
    assert message.header.stamp.sec == STAMP_NS // 10**9
    assert message.header.stamp.nanosec == STAMP_NS % 10**9
    assert message.header.frame_id == 'base'
    for name, value in fields.items():
        assert list(getattr(message, name)) == value if isinstance(value, list) else (
            getattr(message, name) == value)


@pytest.mark.parametrize(('type_name', 'data', 'fields'), CASES,
                         ids=[case[0].rsplit('/', 1)[1] for case in CASES])
def test_rclpy_deserialises_what_we_encode(type_name: str, data: bytes,
                                           fields: dict[str, object]) -> None:
    """The rclpy typesupport reads our bytes to the same values (no DDS involved)."""
    serialization = pytest.importorskip('rclpy.serialization')
    module = pytest.importorskip('tract_estimator_msgs.msg')
    message_type = getattr(module, type_name.rsplit('/', 1)[-1])
    message = serialization.deserialize_message(data, message_type)
    assert message.header.stamp.nanosec == STAMP_NS % 10**9
    for name, value in fields.items():
        assert list(getattr(message, name)) == value if isinstance(value, list) else (
            getattr(message, name) == value)


@pytest.mark.parametrize(('type_name', 'data', 'fields'), CASES,
                         ids=[case[0].rsplit('/', 1)[1] for case in CASES])
@pytest.mark.parametrize('frame_id', ['', 'b', 'base_link', 'frame_of_seven_'])
def test_decode_reads_back_what_encode_wrote(type_name: str, data: bytes,
                                             fields: dict[str, object], frame_id: str) -> None:
    """Decoding inverts encoding for any frame id length (every padding case)."""
    layout = LAYOUTS[type_name]
    original = decode(layout, data)
    assert original is not None
    header, values = original
    again = encode(layout, header.stamp_ns, frame_id, values)
    decoded = decode(layout, again)
    assert decoded is not None
    assert decoded[0].frame_id == frame_id
    assert decoded[0].stamp_ns == STAMP_NS
    assert decoded[1] == values
    assert decode(layout, again[:-1]) is None
    padded = again + b'\x00' * (-len(again) % 4)
    assert decode(layout, padded) == decoded
    assert decode(layout, padded + b'\x00') is None


def test_padding_is_zero() -> None:
    """Alignment padding is zero, so equal values give equal bytes."""
    data = encode_wheel_quad(0, '', (0.0,) * 4)
    assert data == b'\x00\x01\x00\x00' + b'\x00' * 8 + b'\x01\x00\x00\x00' + b'\x00' * 4 + (
        b'\x00' * 32)


def _pad_to_4(data: bytes, filler: bytes = b'\x00') -> bytes:
    return data + filler * (-len(data) % 4)


@pytest.mark.parametrize('type_name', sorted(LAYOUTS))
@pytest.mark.parametrize('frame_id', ['', 'b', 'abc', 'base_link'])
def test_decode_reads_what_rclpy_serialises(type_name: str, frame_id: str) -> None:
    """Rclpy's bytes (whatever its alignment padding holds) decode to rclpy's own values."""
    serialization = pytest.importorskip('rclpy.serialization')
    module = pytest.importorskip('tract_estimator_msgs.msg')
    std_msgs = pytest.importorskip('std_msgs.msg')
    builtin = pytest.importorskip('builtin_interfaces.msg')
    message_type = getattr(module, type_name.rsplit('/', 1)[-1])
    message = message_type(header=std_msgs.Header(
        stamp=builtin.Time(sec=1_700_000_012, nanosec=345_678_901), frame_id=frame_id))
    layout = LAYOUTS[type_name]
    for field in layout.fields:  # distinct non-zero values, in each field's type
        current = getattr(message, field.name)
        if field.primitive.struct_code == 'd':
            setattr(message, field.name, [0.25 * (index + 1) for index in range(field.count)]
                    if field.count > 1 else -7.5)
        elif field.primitive.struct_code == '?':
            setattr(message, field.name, True)
        else:
            setattr(message, field.name, type(current)(3))
    data = serialization.serialize_message(message)
    for candidate in (data, _pad_to_4(data), _pad_to_4(data, b'\xa5')):
        decoded = decode(layout, candidate)
        assert decoded is not None, candidate.hex()
        header, values = decoded
        assert header.stamp_ns == STAMP_NS
        assert header.frame_id == frame_id
        again = serialization.deserialize_message(candidate, message_type)
        expected = []
        for field in layout.fields:
            value = getattr(again, field.name)
            expected.extend(value) if field.count > 1 else expected.append(value)
        assert list(values) == expected


@pytest.mark.parametrize('data', [
    b'',
    b'\x00\x01\x00\x00',
    b'\x00\x00\x00\x00' + encode_wheel_quad(STAMP_NS, 'base', (1.0, 2.0, 3.0, 4.0))[4:],
    b'\x00\x07\x00\x00' + encode_wheel_quad(STAMP_NS, 'base', (1.0, 2.0, 3.0, 4.0))[4:],
    encode_wheel_quad(STAMP_NS, 'base', (1.0, 2.0, 3.0, 4.0)) + b'\x00\x00\x00\x00',
    encode_wheel_quad(STAMP_NS, 'base', (1.0, 2.0, 3.0, 4.0)).replace(b'base', b'ba\xffe'),
    encode_wheel_quad(STAMP_NS, 'base', (1.0, 2.0, 3.0, 4.0)).replace(b'base\x00', b'bases'),
], ids=['empty', 'header only', 'big-endian', 'XCDR2', 'four more bytes', 'not UTF-8',
        'frame id without NUL'])
def test_decode_leaves_other_bytes_to_a_general_decoder(data: bytes) -> None:
    """Anything but our little-endian layout (and rmw's trailing padding) gives None."""
    assert decode(LAYOUTS['tract_estimator_msgs/msg/WheelSpeeds'], data) is None


def test_decode_takes_the_padding_the_options_announce() -> None:
    """Encapsulation options 00 02 announce two bytes of trailing padding (XTypes 1.3)."""
    layout = LAYOUTS['tract_estimator_msgs/msg/GearState']
    data = encode_gear_state(STAMP_NS, 'base', 2)  # 22 bytes
    announced = data[:3] + b'\x02' + data[4:] + b'\x00\x00'
    decoded = decode(layout, announced)
    assert decoded is not None
    assert decoded[1] == (2,)
    assert decode(layout, data[:3] + b'\x01' + data[4:] + b'\x00\x00') is None


@given(case=st.sampled_from(CASES), flips=st.lists(st.tuples(st.integers(0, 200),
                                                             st.integers(0, 255)),
                                                   max_size=3),
       cut=st.integers(0, 8), extra=st.binary(max_size=6))
def test_decode_fields_without_values_checks_alike(case: tuple[str, bytes, object],
                                                   flips: list[tuple[int, int]], cut: int,
                                                   extra: bytes) -> None:
    """values=False accepts exactly what decoding the values accepts, with the same header."""
    type_name, data, _ = case
    damaged = bytearray(data)
    for offset, value in flips:
        if offset < len(damaged):
            damaged[offset] = value
    mutated = bytes(damaged[:len(damaged) - cut]) + extra
    layout_codec = LayoutCodec(LAYOUTS[type_name])
    full = layout_codec.decode_fields(mutated)
    checked = layout_codec.decode_fields(mutated, values=False)
    assert (full is None) == (checked is None)
    if full is not None and checked is not None:
        assert checked == (full[0], full[1], ())


@given(case=st.sampled_from(CASES), before=st.binary(max_size=9), after=st.binary(max_size=9),
       cut=st.integers(0, 5))
def test_decode_fields_reads_a_message_where_it_lies(case: tuple[str, bytes, object],
                                                     before: bytes, after: bytes,
                                                     cut: int) -> None:
    """start/end: a message inside a larger buffer decodes as the message on its own."""
    type_name, data, _ = case
    message = data[:len(data) - cut]
    buffer = before + message + after
    alone = LayoutCodec(LAYOUTS[type_name]).decode_fields(message)
    inside = LayoutCodec(LAYOUTS[type_name]).decode_fields(
        buffer, start=len(before), end=len(before) + len(message))
    assert inside == alone
