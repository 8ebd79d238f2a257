"""The node's output bytes are those its rclpy messages gave over DDS before it published CDR.

Until it published serialized bytes, the node built one rclpy message per output topic
(``ros.conversions.output_messages``, still there) and rclpy serialised it. Here the records of
recorded input streams go out both ways over DDS in one process, typed messages on one set of
topics and :class:`~tract_estimator.messages.outputs.OutputEncoder` bytes on another, and a raw
subscriber compares what arrives, byte for byte. With ``tests/replay/test_live.py`` (the node's
live bytes are the offline replay's) this says the node sends what it sent before.

One difference: rclpy's serialisation leaves the alignment padding after the frame id as the
previous message of the publisher left it (``abc`` after ``base_link`` carries ``ase``), where
the encoder always writes zeros. With one frame id per stream (the bags) the bytes are equal
throughout; when the frame id changes they are equal outside that padding.
"""

from __future__ import annotations

import dataclasses
import math

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.messages.layouts import LAYOUTS, MessageLayout
from tract_estimator.messages.outputs import OUTPUTS, OutputEncoder
from tract_estimator.messages.topics import INPUT_TOPICS
from tract_estimator.replay.conversions import input_from_cdr
from tract_estimator.replay.golden import read_expectation
from tract_estimator.ros.conversions import OUTPUT_MESSAGE_TYPES, output_messages
from tract_estimator.runtime import (
    Estimator,
    InputName,
    OutputRecord,
    Status,
    WheelSpeedSample,
)

from .harness import REPO_ROOT, Ros, wait_until

BAGS = ('mu_step_dry_to_ice', 'shifts_all_gears')
"""A friction step (several friction sources) and every gear."""
FRAME_IDS = ('', 'a', 'ab', 'abc', 'odom', 'frame', 'camera', 'lidar_0', 'base_link',
             'a_frame_of_16_ch')
"""Frame ids of every length modulo 8 (0 to 7, then 9 and 16): each puts the float64 fields
after a different alignment padding and the message's end at a different multiple of 4."""
_KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                       depth=1)


def _records(name: str) -> list[tuple[OutputRecord, str]]:
    """Every output of an offline run of the bag's inputs, with the wheel speeds' frame id."""
    params_path = REPO_ROOT / read_expectation(REPO_ROOT / 'bags' / f'{name}.expected.json')[
        'params']
    estimator = Estimator(load_params(params_path), load_settings(params_path))
    topics = {f'/{name.value}': name for name in InputName}
    records = []
    with BagReader(REPO_ROOT / 'bags' / f'{name}.mcap') as reader:
        for message in reader.messages(list(topics)):
            input_name = topics[message.channel.topic]
            decoded = input_from_cdr(input_name, LAYOUTS[INPUT_TOPICS[input_name.value]],
                                     message.data, message.log_time_ns)
            assert decoded is not None
            sample = decoded.sample
            if isinstance(sample, WheelSpeedSample):
                records.append((estimator.on_wheel_speeds(sample).record, decoded.frame_id))
            elif input_name is InputName.ENGINE_TORQUE:
                estimator.on_engine_torque(sample)  # type: ignore[arg-type]
            else:
                estimator.on_gear(sample)  # type: ignore[arg-type]
    return records


def test_encoder_bytes_are_the_rclpy_messages_bytes(ros: Ros) -> None:
    """Two bags' outputs, some under other frame ids, statuses and NaN: the same bytes."""
    streams = [_records(name) for name in BAGS]
    records = [item for stream in streams for item in stream]
    one_frame_id = len(records)
    sample = [record for record, _ in streams[0][::50]]
    records += [(record, frame_id) for record in sample for frame_id in FRAME_IDS]
    records += [(dataclasses.replace(record, status=status, margin=math.nan,
                                     torque_cap_nm=math.inf), 'odom')
                for record in sample for status in Status]
    assert len({record.friction_source for record, _ in records}) > 1

    ros.init()
    sender = Node('sender', context=ros.context)
    receiver = Node('receiver', context=ros.context)
    received: dict[str, list[bytes]] = {}
    publishers = {}
    for output in OUTPUTS:
        message_type = OUTPUT_MESSAGE_TYPES[output.type_name]
        for way in ('typed', 'raw'):
            topic = f'{way}/{output.topic}'
            received[topic] = []
            publishers[topic] = sender.create_publisher(message_type, topic, _KEEP_ALL)
            receiver.create_subscription(message_type, topic, received[topic].append,
                                         _KEEP_ALL, raw=True)
    ros.spin(receiver)
    assert wait_until(lambda: all(pub.get_subscription_count() for pub in publishers.values()))
    encoder = OutputEncoder()
    for record, frame_id in records:
        for (output, message), data in zip(output_messages(record, frame_id),
                                           encoder.encode(record, frame_id), strict=True):
            publishers[f'typed/{output.topic}'].publish(message)
            publishers[f'raw/{output.topic}'].publish(data)
    assert wait_until(lambda: all(len(items) == len(records) for items in received.values()),
                      timeout_s=60.0)
    for output in OUTPUTS:
        typed, raw = received[f'typed/{output.topic}'], received[f'raw/{output.topic}']
        for index, (expected, actual) in enumerate(zip(typed, raw, strict=True)):
            where = (output.topic, index, expected.hex(), actual.hex())
            if index < one_frame_id:
                assert actual == expected, where
                continue
            padding = _frame_id_padding(output.layout, expected)
            assert actual[:padding.start] == expected[:padding.start], where
            assert actual[padding.stop:] == expected[padding.stop:], where
            assert set(actual[padding]) <= {0}, where
    sender.destroy_node()


def _frame_id_padding(layout: MessageLayout, data: bytes) -> slice:
    """Where the alignment padding between the frame id's NUL and the first field is."""
    frame_id_end = 16 + int.from_bytes(data[12:16], 'little')
    first = layout.fields[0].primitive.size
    return slice(frame_id_end, frame_id_end + (-(frame_id_end - 4) % first))
