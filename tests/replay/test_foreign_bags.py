"""Damaged, compressed and foreign bags: a BagError in one line, or a correct replay."""

from __future__ import annotations

import struct
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2.writer import Writer as Ros2Writer

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import BagReader, BagWriter, OfferedQos
from tract_estimator.config.params_file import load_params
from tract_estimator.core.params import TractionParams
from tract_estimator.messages.cdr import (
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.topics import INPUT_TOPICS
from tract_estimator.replay import replay_offline

TractRunner = Callable[..., subprocess.CompletedProcess[str]]
START_NS = 1_000_000_000_000
STEP_NS = 10_000_000


@pytest.fixture
def params(repo_root: Path) -> TractionParams:
    """The default vehicle."""
    return load_params(repo_root / 'config' / 'default.yaml')


def _one_line(result: subprocess.CompletedProcess[str], *texts: str) -> None:
    assert result.returncode == 2, result.stderr
    assert result.stderr.count('\n') == 1, result.stderr
    assert 'Traceback' not in result.stderr
    for text in texts:
        assert text in result.stderr, result.stderr


def _inputs(index: int) -> list[tuple[str, int, bytes]]:
    """One 100 Hz step of the three inputs: (relative topic, log time, CDR)."""
    stamp = START_NS + index * STEP_NS
    return [('engine_torque', stamp, encode_engine_torque(stamp, 'b', 100.0)),
            ('gear', stamp + 1, encode_gear_state(stamp, 'b', 1)),
            ('wheel_speeds', stamp + 2, encode_wheel_quad(stamp, 'b', (10.0,) * 4))]


def _mcap_bag(path: Path, *, compression: CompressionType = CompressionType.NONE,
              steps: int = 300, enable_crcs: bool = True,
              texts: dict[str, str] | None = None,
              data: Callable[[str, int, bytes], bytes] | None = None) -> Path:
    """A bag of the three inputs written by mcap's own Writer (chunks of 4 KiB)."""
    with path.open('wb') as stream:
        writer = Writer(stream, chunk_size=4096, compression=compression,
                        index_types=IndexType.ALL, enable_crcs=enable_crcs)
        writer.start(profile='ros2', library='test')
        ids = {}
        for relative, type_name in INPUT_TOPICS.items():
            definition = message_definition(type_name)
            text = (texts or {}).get(relative, definition.text)
            schema = writer.register_schema(definition.type_name, 'ros2msg', text.encode())
            ids[relative] = writer.register_channel(f'/{relative}', 'cdr', schema)
        for index in range(steps):
            for relative, log_time, encoded in _inputs(index):
                payload = data(relative, index, encoded) if data else encoded
                writer.add_message(ids[relative], log_time, payload, log_time)
        writer.finish()
    return path


def _with_stamp(data: bytes, sec: int, nanosec: int) -> bytes:
    return data[:4] + struct.pack('<iI', sec, nanosec) + data[12:]


def test_stamp_with_nanosec_beyond_1e9_is_one_line(tract: TractRunner, tmp_path: Path) -> None:
    """A stamp (2147483647, 4294967295) is refused by topic and log time, not wrapped."""
    bag = _mcap_bag(tmp_path / 'stamp.mcap', data=lambda relative, index, data: (
        _with_stamp(data, 2_147_483_647, 4_294_967_295)
        if relative == 'wheel_speeds' and index == 7 else data))
    result = tract('replay', bag, '--params', 'config/default.yaml', '--out', tmp_path / 'o.mcap')
    _one_line(result, str(bag), '/wheel_speeds', 'nanosec 4294967295', 'not a ROS Time')
    assert not (tmp_path / 'o.mcap').exists()


def test_log_time_after_2038_for_a_zero_stamp_is_one_line(tract: TractRunner,
                                                          tmp_path: Path) -> None:
    """A zero stamp stands in for the log time; one past 2038 cannot be an output stamp."""
    bag = tmp_path / 'late.mcap'
    with BagWriter(bag) as writer:
        ids = {relative: writer.add_topic(f'/{relative}', type_name,
                                          qos=OfferedQos.SENSOR_DATA)
               for relative, type_name in INPUT_TOPICS.items()}
        late = 2**31 * 1_000_000_000 + 5
        for relative, _, data in _inputs(0):
            writer.write(ids[relative], late, _with_stamp(data, 0, 0))
    result = tract('replay', bag, '--params', 'config/default.yaml', '--out', tmp_path / 'o.mcap')
    _one_line(result, str(bag), 'outside what a ROS Time holds')


def test_latest_valid_stamp_comes_out_unchanged(tmp_path: Path, params: TractionParams) -> None:
    """The last stamp a ROS Time holds goes through to the outputs as it is."""
    bag = _mcap_bag(tmp_path / 'edge.mcap', steps=3, data=lambda relative, index, data: (
        _with_stamp(data, 2_147_483_647, 999_999_990 + index)))
    out = tmp_path / 'out.mcap'
    replay_offline(bag, params, out)
    with BagReader(out) as reader:
        stamps = [struct.unpack_from('<iI', message.data, 4) for message in reader.messages(
            ['/wheel_loads', '/traction_state', '/torque_cap'])]
    assert stamps == [(2_147_483_647, 999_999_990 + index) for index in range(3)
                      for _ in range(3)]


def test_flipped_byte_in_the_summary_schema_is_one_line(tract: TractRunner, repo_root: Path,
                                                        tmp_path: Path) -> None:
    """'fWame_id' in the summary: refused in one line (CRC checked, or the fields compared)."""
    for crcs in (True, False):
        bag = _mcap_bag(tmp_path / f'flip-{crcs}.mcap', enable_crcs=crcs)
        data = bytearray(bag.read_bytes())
        data[data.rindex(b'frame_id') + 1] = ord('W')
        bag.write_bytes(bytes(data))
        result = tract('replay', bag, '--params', 'config/default.yaml',
                       '--out', tmp_path / 'o.mcap')
        _one_line(result, str(bag), 'summary section is damaged' if crcs else 'fWame_id')


@pytest.mark.parametrize('compression', [CompressionType.ZSTD, CompressionType.LZ4])
def test_damaged_compressed_chunks_are_bag_errors(tmp_path: Path, params: TractionParams,
                                                  compression: CompressionType) -> None:
    """Bytes flipped anywhere in zstd or lz4 chunks: a BagError or a replay, nothing else."""
    bag = _mcap_bag(tmp_path / 'compressed.mcap', compression=compression)
    pristine = bag.read_bytes()
    expected = replay_offline(bag, params, tmp_path / 'expected.mcap')
    errors = 0
    for position in range(9, len(pristine) - 200, max(1, len(pristine) // 60)):
        damaged = bytearray(pristine)
        damaged[position] ^= 0x5A
        bag.write_bytes(bytes(damaged))
        try:
            summary = replay_offline(bag, params, tmp_path / 'out.mcap')
        except BagError as err:
            assert '\n' not in str(err)
            errors += 1
        else:
            assert summary.outputs <= expected.outputs
    assert errors > 0


def test_damaged_compressed_chunk_on_the_command_line(tract: TractRunner, tmp_path: Path) -> None:
    """A zstd bag (mcap_ros2's default) with a damaged chunk: one line, exit 2."""
    bag = _mcap_bag(tmp_path / 'zstd.mcap', compression=CompressionType.ZSTD)
    data = bytearray(bag.read_bytes())
    data[len(data) // 3] ^= 0xFF
    bag.write_bytes(bytes(data))
    result = tract('replay', bag, '--params', 'config/default.yaml', '--out', tmp_path / 'o.mcap')
    _one_line(result, str(bag))


@pytest.mark.parametrize(('old', 'new'), [('MSG: std_msgs/Header', 'MSG: std_msgs/He$der'),
                                          ('std_msgs/Header header', 'std_msgs/He$der header')])
def test_damaged_schema_name_is_one_line(tract: TractRunner, tmp_path: Path, old: str,
                                         new: str) -> None:
    """A dependency's name damaged in the schema text (InvalidResourceName): one line."""
    text = message_definition(INPUT_TOPICS['wheel_speeds']).text.replace(old, new, 1)
    bag = _mcap_bag(tmp_path / 'name.mcap', texts={'wheel_speeds': text})
    result = tract('replay', bag, '--params', 'config/default.yaml', '--out', tmp_path / 'o.mcap')
    _one_line(result, str(bag), '/wheel_speeds')


def _ros2_bag(path: Path, texts: dict[str, str],
              values: Callable[[str, int], dict[str, Any]]) -> Path:
    """A bag written by mcap_ros2's Writer with the given definitions (messages from dicts)."""
    with path.open('wb') as stream:
        writer = Ros2Writer(stream)
        schemas = {relative: writer.register_msgdef(INPUT_TOPICS[relative], text)
                   for relative, text in texts.items()}
        for index in range(50):
            stamp = START_NS + index * STEP_NS
            header = {'stamp': {'sec': stamp // 10**9, 'nanosec': stamp % 10**9},
                      'frame_id': 'base_link'}
            for offset, relative in enumerate(texts):
                writer.write_message(f'/{relative}', schemas[relative],
                                     {'header': header, **values(relative, index)},
                                     log_time=stamp + offset, publish_time=stamp + offset)
        writer.finish()
    return path


def _ours(relative: str) -> str:
    return message_definition(INPUT_TOPICS[relative]).text


def _values(relative: str, index: int) -> dict[str, Any]:
    if relative == 'engine_torque':
        return {'torque_nm': 80.0}
    if relative == 'gear':
        return {'gear': 2}
    return {'front_left': 20.0, 'front_right': 20.0, 'rear_left': 20.0, 'rear_right': 20.0}


@pytest.mark.parametrize(('relative', 'old', 'new', 'value', 'field'), [
    ('wheel_speeds', 'float64', 'string', {'front_left': '20.0', 'front_right': '20.0',
                                           'rear_left': '20.0', 'rear_right': '20.0'},
     'field front_left: string'),
    ('gear', 'int8 gear ', 'float64 gear ', {'gear': 2.7}, 'field gear: float64'),
    ('wheel_speeds', 'float64', 'float32', None, 'field front_left: float32'),
])
def test_another_definition_under_our_type_name_is_refused(
        tract: TractRunner, tmp_path: Path, relative: str, old: str, new: str,
        value: dict[str, Any] | None, field: str) -> None:
    """String wheel speeds, a float64 gear, a float32 schema: refused by topic and field."""
    texts = {name: _ours(name) for name in INPUT_TOPICS}
    texts[relative] = texts[relative].replace(old, new)

    def values(name: str, index: int) -> dict[str, Any]:
        return value if name == relative and value is not None else _values(name, index)

    bag = _ros2_bag(tmp_path / 'other.mcap', texts, values)
    if value is None:  # the float32 schema over the float64 bytes of our encoder
        with BagReader(bag) as reader:
            channels = reader.channels
        assert any(channel.topic == f'/{relative}' for channel in channels)
    result = tract('replay', bag, '--params', 'config/default.yaml', '--out', tmp_path / 'o.mcap')
    _one_line(result, str(bag), f'/{relative}', field, 'not the installed definition')
    assert not (tmp_path / 'o.mcap').exists()


def test_bag_written_by_rosbags_replays(tmp_path: Path, params: TractionParams) -> None:
    """A bag of rosbags' writer (its own schema text and type hashes) replays."""
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as RosbagsWriter
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    for type_name in INPUT_TOPICS.values():
        store.register(get_types_from_msg(message_definition(type_name).text, type_name))
    folder = tmp_path / 'rosbags'
    with RosbagsWriter(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {relative: writer.add_connection(f'/{relative}', type_name,
                                                       typestore=store)
                       for relative, type_name in INPUT_TOPICS.items()}
        for index in range(50):
            for relative, log_time, data in _inputs(index):
                writer.write(connections[relative], log_time, data)
    summary = replay_offline(folder, params, tmp_path / 'out.mcap')
    assert summary.outputs == 50 and summary.status_counts['ok'] == 50
