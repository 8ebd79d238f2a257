"""The MCAP bag writer and reader."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from tract_estimator.bag.errors import BagError, OutputError
from tract_estimator.bag.mcap_bag import (
    PROFILE,
    BagReader,
    BagWriter,
    OfferedQos,
    offered_qos_yaml,
)
from tract_estimator.messages.cdr import encode_engine_torque
from tract_estimator.messages.definitions import message_definition

TORQUE = 'tract_estimator_msgs/msg/EngineTorque'


@pytest.mark.parametrize('qos', [*OfferedQos])
def test_qos_yaml_is_rosbag2_jazzy_shape(qos: OfferedQos) -> None:
    """The QoS metadata is a one-profile YAML list with version-9 enum names."""
    profiles = yaml.safe_load(offered_qos_yaml(qos))
    assert profiles == [{
        'history': 'unknown', 'depth': 0, 'reliability': qos.value, 'durability': 'volatile',
        'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807}, 'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}]


def test_written_bag_has_rosbag2_records(tmp_path: Path) -> None:
    """Profile ros2, ros2msg schema with the full text, cdr channel metadata, statistics."""
    path = tmp_path / 'bag.mcap'
    with BagWriter(path) as writer:
        channel = writer.add_topic('/engine_torque', TORQUE, qos=OfferedQos.SENSOR_DATA)
        for index in range(10):
            writer.write(channel, 100 + index, encode_engine_torque(index, '', 1.0))
    with path.open('rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert reader.get_header().profile == PROFILE
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 10
    assert summary.chunk_indexes
    (schema,) = summary.schemas.values()
    assert schema.encoding == 'ros2msg'
    assert schema.data.decode() == message_definition(TORQUE).text
    (written,) = summary.channels.values()
    assert written.message_encoding == 'cdr'
    assert written.metadata['topic_type_hash'] == message_definition(TORQUE).type_hash
    assert 'best_effort' in written.metadata['offered_qos_profiles']


def test_exception_inside_the_block_leaves_no_file(tmp_path: Path) -> None:
    """Leaving the writer on an exception (Ctrl-C too) writes nothing under the final name."""
    path = tmp_path / 'bag.mcap'
    with pytest.raises(KeyboardInterrupt), BagWriter(path) as writer:
        channel = writer.add_topic('/engine_torque', TORQUE, qos=OfferedQos.SENSOR_DATA)
        writer.write(channel, 1, encode_engine_torque(1, '', 1.0))
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_exception_leaves_an_existing_file_untouched(tmp_path: Path) -> None:
    """A failed write does not touch an existing file of the same name."""
    path = tmp_path / 'bag.mcap'
    path.write_bytes(b'the old file')
    with pytest.raises(RuntimeError), BagWriter(path) as writer:
        channel = writer.add_topic('/engine_torque', TORQUE, qos=OfferedQos.SENSOR_DATA)
        writer.write(channel, 1, encode_engine_torque(1, '', 1.0))
        raise RuntimeError('failed half way')
    assert path.read_bytes() == b'the old file'
    assert [entry.name for entry in tmp_path.iterdir()] == ['bag.mcap']


def test_bag_appears_only_when_finished(tmp_path: Path) -> None:
    """While the writer is open only a hidden .partial file exists; finish renames it."""
    path = tmp_path / 'bag.mcap'
    with BagWriter(path) as writer:
        channel = writer.add_topic('/engine_torque', TORQUE, qos=OfferedQos.SENSOR_DATA)
        writer.write(channel, 1, encode_engine_torque(1, '', 1.0))
        (partial,) = tmp_path.iterdir()
        assert partial.name.startswith('.bag.mcap.') and partial.name.endswith('.partial')
        assert not path.exists()
    assert [entry.name for entry in tmp_path.iterdir()] == ['bag.mcap']
    with BagReader(path) as reader:
        assert reader.message_count == 1


def test_reader_orders_by_log_time(tmp_path: Path) -> None:
    """Messages written out of order come back in log-time order."""
    path = tmp_path / 'bag.mcap'
    with BagWriter(path) as writer:
        channel = writer.add_topic('/engine_torque', TORQUE, qos=OfferedQos.SENSOR_DATA)
        for log_time in (30, 10, 20):
            writer.write(channel, log_time, encode_engine_torque(log_time, '', 1.0))
    with BagReader(path) as reader:
        assert [message.log_time_ns for message in reader.messages()] == [10, 20, 30]
        decoded = reader.decode(next(iter(reader.messages())))
        assert decoded.torque_nm == 1.0


def test_missing_output_directories_are_created(tmp_path: Path) -> None:
    """An output in a directory that does not exist yet creates it."""
    path = tmp_path / 'new' / 'folder' / 'bag.mcap'
    with BagWriter(path):
        pass
    with BagReader(path) as reader:
        assert reader.message_count == 0


def test_output_under_a_file_is_an_output_error(tmp_path: Path) -> None:
    """An output whose directory would be an existing file is an OutputError naming it."""
    (tmp_path / 'plain').write_text('a file')
    with pytest.raises(OutputError, match='a file is in the way') as caught:
        BagWriter(tmp_path / 'plain' / 'bag.mcap')
    assert 'plain' in str(caught.value)


def test_empty_directory_is_a_bag_error(tmp_path: Path) -> None:
    """A directory without .mcap files is not a bag."""
    with pytest.raises(BagError, match=r'without any \.mcap'):
        BagReader(tmp_path)


def test_non_mcap_storage_is_refused(tmp_path: Path) -> None:
    """A rosbag2 directory of sqlite3 storage is refused with the conversion hint."""
    (tmp_path / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n'
        '  relative_file_paths: [a.db3]\n')
    with pytest.raises(BagError, match='ros2 bag convert'):
        BagReader(tmp_path)
