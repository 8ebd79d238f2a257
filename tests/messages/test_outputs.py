"""The layouts and the output field table against the generated messages, and round trips."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tract_estimator.core.friction import FrictionSource
from tract_estimator.messages.cdr import ENCAPSULATION_LE, decode, encode
from tract_estimator.messages.layouts import LAYOUTS, Primitive, layout_of
from tract_estimator.messages.outputs import (
    OUTPUTS,
    TORQUE_CAP,
    OutputEncoder,
    OutputTopic,
    _agrees,
    direct_message,
    encode_outputs,
    message_columns,
    record_from_values,
)
from tract_estimator.messages.topics import OUTPUT_TOPICS, TRUTH_TOPICS
from tract_estimator.runtime import OutputRecord, Status

_ROS_TYPES = {Primitive.FLOAT64: 'double', Primitive.INT8: 'int8', Primitive.UINT8: 'uint8',
              Primitive.BOOL: 'boolean'}


@pytest.mark.parametrize('type_name', sorted(LAYOUTS))
def test_layout_is_the_generated_message(type_name: str) -> None:
    """Each layout lists exactly the generated message's fields after the header, in order."""
    module = pytest.importorskip('tract_estimator_msgs.msg')
    message_type = getattr(module, type_name.rsplit('/', 1)[-1])
    generated = list(message_type.get_fields_and_field_types().items())
    assert generated[0] == ('header', 'std_msgs/Header')
    ours = [(field.name, _ROS_TYPES[field.primitive] + (f'[{field.count}]' if field.count > 1
                                                         else ''))
            for field in LAYOUTS[type_name].fields]
    assert generated[1:] == ours


def test_layout_of_accepts_both_type_name_forms() -> None:
    """``pkg/Type`` and ``pkg/msg/Type`` name the same layout; other types have none."""
    assert layout_of('tract_estimator_msgs/TorqueCap') is LAYOUTS[
        'tract_estimator_msgs/msg/TorqueCap']
    assert layout_of('std_msgs/msg/Float64') is None


def test_output_table_covers_every_field_and_attribute_once() -> None:
    """Each output message field is in the table once, in order; each attribute in one field."""
    assert {output.topic: output.type_name for output in OUTPUTS} == OUTPUT_TOPICS
    carried: list[tuple[str, int | None]] = []
    for output in OUTPUTS:
        assert [field.message_field for field in output.fields] == [
            field.name for field in output.layout.fields]
        for field, layout_field in zip(output.fields, output.layout.fields, strict=True):
            assert len(field.columns) == layout_field.count
            carried.append((field.attribute, field.index))
    # TractionState and FrictionEstimate both carry the friction coefficient in use.
    assert len(carried) == len(set(carried)) + 1
    assert carried.count(('friction_coefficient', None)) == 2
    unpublished = {'stamp_ns', 'engine_torque_nm', 'gear'}
    attributes = {field.name for field in dataclasses.fields(OutputRecord)} - unpublished
    assert {attribute for attribute, _ in carried} == attributes


def test_truth_tables_share_the_outputs_columns() -> None:
    """A truth topic's columns are those of the output of the same type."""
    assert message_columns(TRUTH_TOPICS['truth/wheel_loads']) == (
        'front_left_n', 'front_right_n', 'rear_left_n', 'rear_right_n')
    assert 'slip_ratio_rear_right' in message_columns(TRUTH_TOPICS['truth/traction_state'])


_finite = st.floats(allow_nan=False, width=64)
_quads = st.tuples(_finite, _finite, _finite, _finite)
_any_float = st.floats(width=64)
_any_quads = st.tuples(_any_float, _any_float, _any_float, _any_float)


def _record(loads: tuple[float, float, float, float], slip: tuple[float, float, float, float],
            scalars: list[float], status: Status, active: bool, source: FrictionSource,
            stamp: int) -> OutputRecord:
    """A record from ten scalars: drive force ... torque cap, then friction std, bound, use."""
    return OutputRecord(
        stamp_ns=stamp, status=status, wheel_loads_n=loads, drive_force_n=scalars[0],
        traction_limit_n=scalars[1], margin=scalars[2], speed_mps=scalars[3],
        accel_mps2=scalars[4], friction_coefficient=scalars[5], slip_ratio=slip,
        torque_cap_nm=scalars[6], cap_active=active, engine_torque_nm=12.0, gear=2,
        friction_std=scalars[7], friction_lower_bound=scalars[8],
        friction_utilization=scalars[9], friction_source=source)


@given(loads=_any_quads, slip=_any_quads, scalars=st.lists(_any_float, min_size=11,
                                                           max_size=11),
       status=st.sampled_from(list(Status)), active=st.booleans(),
       source=st.sampled_from(list(FrictionSource)),
       stamp=st.integers(min_value=0, max_value=2**31 * 10**9 - 1),
       frames=st.lists(st.text(max_size=12), min_size=1, max_size=3))
def test_encoder_writes_each_topics_values(loads: tuple[float, float, float, float],
                                           slip: tuple[float, float, float, float],
                                           scalars: list[float], status: Status, active: bool,
                                           source: FrictionSource, stamp: int,
                                           frames: list[str]) -> None:
    """OutputEncoder (all at once, or into sinks) gives encode() of each topic's values().

    Also for topics without a written-out message function (the table's getters).
    """
    record = _record(loads, slip, scalars, status, active, source, stamp)
    renamed = [dataclasses.replace(output, topic=f'renamed_{output.topic}')
               for output in OUTPUTS]
    assert all(direct_message(output) is None for output in renamed)
    encoder, by_table = OutputEncoder(), OutputEncoder(renamed)
    for frame in frames:
        expected = [encode(output.layout, stamp, frame, output.values(record))
                    for output in OUTPUTS]
        assert encoder.encode(record, frame) == expected
        assert _encoded_into(encoder, record, frame) == expected
        assert by_table.encode(record, frame) == expected
        assert _encoded_into(by_table, record, frame) == expected


def _encoded_into(encoder: OutputEncoder, record: OutputRecord, frame: str) -> list[bytes]:
    """What encode_into hands its sinks, topic by topic, in the order it calls them."""
    received: list[tuple[int, bytes]] = []
    sinks = [functools.partial(lambda index, data: received.append((index, data)), index)
             for index in range(len(OUTPUTS))]
    encoder.encode_into(record, frame, sinks)
    assert [index for index, _ in received] == list(range(len(OUTPUTS)))
    return [data for _, data in received]


@given(loads=_quads, slip=_quads, scalars=st.lists(_finite, min_size=7, max_size=7),
       status=st.sampled_from(list(Status)), active=st.booleans(),
       source=st.sampled_from(list(FrictionSource)),
       stamp=st.integers(min_value=0, max_value=2**31 * 10**9 - 1),
       frame=st.text(max_size=12))
def test_record_survives_cdr(loads: tuple[float, float, float, float],
                             slip: tuple[float, float, float, float], scalars: list[float],
                             status: Status, active: bool, source: FrictionSource, stamp: int,
                             frame: str) -> None:
    """encode_outputs, decode and record_from_values give back the same record, bit for bit."""
    record = _record(loads, slip, [*scalars, *scalars[:3]], status, active, source, stamp)
    encoded = encode_outputs(record, frame)
    assert list(encoded) == [output.topic for output in OUTPUTS]
    values = {}
    for output in OUTPUTS:
        decoded = decode(output.layout, encoded[output.topic])
        assert decoded is not None
        header, values[output.topic] = decoded
        assert (header.stamp_ns, header.frame_id) == (stamp, frame)
    again = record_from_values(values, stamp_ns=stamp, engine_torque_nm=12.0, gear=2)
    assert again == record
    assert all(math.copysign(1.0, a) == math.copysign(1.0, b)
               for a, b in zip(again.wheel_loads_n, record.wheel_loads_n, strict=True))


@pytest.mark.parametrize('output', OUTPUTS, ids=[output.topic for output in OUTPUTS])
def test_every_topic_has_a_written_out_message_that_agrees(output: OutputTopic) -> None:
    """The encoder's fast message function of each topic is there and gives the table's bytes."""
    assert direct_message(output) is not None


def test_written_out_messages_that_disagree_are_not_used() -> None:
    """A message function that swaps two fields, or lacks one, does not pass the probe."""
    def swapped(pack: Callable[..., bytes], sec: object, nanosec: object, size: int,
                frame: bytes, record: OutputRecord) -> bytes:
        return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, record.cap_active,
                    record.torque_cap_nm)

    def short(pack: Callable[..., bytes], sec: object, nanosec: object, size: int,
              frame: bytes, record: OutputRecord) -> bytes:
        return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, record.torque_cap_nm)

    def right(pack: Callable[..., bytes], sec: object, nanosec: object, size: int,
              frame: bytes, record: OutputRecord) -> bytes:
        return pack(ENCAPSULATION_LE, sec, nanosec, size, frame, record.torque_cap_nm,
                    record.cap_active)

    assert not _agrees(swapped, TORQUE_CAP)
    assert not _agrees(short, TORQUE_CAP)
    assert _agrees(right, TORQUE_CAP)
