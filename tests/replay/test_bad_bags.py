"""Replay of bad bags, foreign bags and interrupted runs: clear errors, valid outputs."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.writer import Writer as Ros2Writer

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import BagReader, BagWriter, OfferedQos
from tract_estimator.config.params_file import load_params
from tract_estimator.core.params import TractionParams
from tract_estimator.messages.cdr import encode_engine_torque, encode_wheel_quad
from tract_estimator.messages.definitions import message_definition
from tract_estimator.replay import ReplaySettings, replay_offline

BagFactory = Callable[..., Path]
TractRunner = Callable[..., subprocess.CompletedProcess[str]]


@pytest.fixture
def params(repo_root: Path) -> TractionParams:
    """The default vehicle."""
    return load_params(repo_root / 'config' / 'default.yaml')


def _message_count(path: Path) -> int:
    with path.open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    return summary.statistics.message_count


def test_missing_file_is_a_bag_error(tmp_path: Path, params: TractionParams) -> None:
    """A bag path that does not exist names the path; no output is created."""
    with pytest.raises(BagError, match='no such file'):
        replay_offline(tmp_path / 'absent.mcap', params, tmp_path / 'out.mcap')
    assert not (tmp_path / 'out.mcap').exists()


def test_not_an_mcap_is_a_bag_error(tmp_path: Path, params: TractionParams) -> None:
    """A file that is not MCAP at all is reported as such."""
    path = tmp_path / 'notes.mcap'
    path.write_text('not a bag\n')
    with pytest.raises(BagError, match='not an MCAP file'):
        replay_offline(path, params, tmp_path / 'out.mcap')


def test_bag_cut_before_its_first_chunk_is_a_bag_error(input_bag: BagFactory, tmp_path: Path,
                                                      params: TractionParams) -> None:
    """A bag cut short before any complete chunk says so; no output is created."""
    path = input_bag()
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match='cut short') as caught:
        replay_offline(path, params, tmp_path / 'out.mcap')
    assert str(path) in str(caught.value)
    assert list(tmp_path.iterdir()) == [path]


def test_truncated_bag_replays_what_it_holds(input_bag: BagFactory, tmp_path: Path,
                                            params: TractionParams,
                                            caplog: pytest.LogCaptureFixture) -> None:
    """A bag cut short (a killed recorder) replays its complete chunks, with one warning."""
    path = input_bag(seconds=60.0)
    with BagReader(path) as reader:
        total = reader.message_count
    assert total is not None
    data = path.read_bytes()
    path.write_bytes(data[:len(data) * 2 // 3])
    summary = replay_offline(path, params, tmp_path / 'out.mcap')
    assert 0 < summary.copied_messages < total
    (warning,) = [record for record in caplog.records if record.levelname == 'WARNING']
    assert str(path) in warning.getMessage() and 'linear scan' in warning.getMessage()
    assert 'tract repair' in warning.getMessage()


def test_corrupt_chunk_is_an_error_and_leaves_no_output(input_bag: BagFactory, tmp_path: Path,
                                                        params: TractionParams) -> None:
    """Garbage inside a later chunk stops the replay with an error; no output is left."""
    path = input_bag(seconds=60.0)
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 4000] = b'\xff' * 4000
    path.write_bytes(bytes(data))
    out = tmp_path / 'out.mcap'
    with pytest.raises(BagError, match=str(path)):
        replay_offline(path, params, out)
    assert sorted(entry.name for entry in tmp_path.iterdir()) == [path.name]


def _short_wheel_speeds_bag(path: Path) -> Path:
    """Torque, then a wheel_speeds message too short for its schema."""
    with BagWriter(path) as writer:
        ids = {name: writer.add_topic(f'/{name}', f'tract_estimator_msgs/msg/{kind}',
                                      qos=OfferedQos.SENSOR_DATA)
               for name, kind in (('engine_torque', 'EngineTorque'), ('gear', 'GearState'),
                                  ('wheel_speeds', 'WheelSpeeds'))}
        writer.write(ids['engine_torque'], 10, encode_engine_torque(10, '', 50.0))
        writer.write(ids['wheel_speeds'], 20, encode_wheel_quad(20, '', (1.0,) * 4)[:20])
    return path


def test_undecodable_message_is_a_bag_error(tmp_path: Path, params: TractionParams) -> None:
    """A wheel_speeds message too short for its schema is named by topic and log time."""
    path = _short_wheel_speeds_bag(tmp_path / 'short.mcap')
    out = tmp_path / 'out.mcap'
    with pytest.raises(BagError, match=r'/wheel_speeds.*log time 20 ns'):
        replay_offline(path, params, out)
    assert not out.exists()


def test_failed_replay_leaves_an_existing_output_untouched(tmp_path: Path,
                                                           params: TractionParams) -> None:
    """A replay that fails part way does not touch an existing OUT."""
    path = _short_wheel_speeds_bag(tmp_path / 'short.mcap')
    out = tmp_path / 'out.mcap'
    out.write_bytes(b'an earlier result')
    with pytest.raises(BagError):
        replay_offline(path, params, out)
    assert out.read_bytes() == b'an earlier result'
    assert sorted(entry.name for entry in tmp_path.iterdir()) == ['out.mcap', 'short.mcap']


def test_bag_without_inputs_lists_its_topics(tmp_path: Path, params: TractionParams) -> None:
    """A bag lacking an input says which one and lists the topics it has."""
    path = tmp_path / 'torque_only.mcap'
    with BagWriter(path) as writer:
        channel = writer.add_topic('/engine_torque', 'tract_estimator_msgs/msg/EngineTorque',
                                   qos=OfferedQos.SENSOR_DATA)
        writer.write(channel, 1, encode_engine_torque(1, '', 1.0))
    with pytest.raises(BagError, match=r'no gear topic.*no wheel_speeds topic.*/engine_torque'):
        replay_offline(path, params, tmp_path / 'out.mcap')
    assert not (tmp_path / 'out.mcap').exists()


def test_wrong_type_on_an_input_topic(tmp_path: Path, params: TractionParams) -> None:
    """An input topic carrying another type is reported with both types."""
    path = tmp_path / 'wrong.mcap'
    with BagWriter(path) as writer:
        for name, kind in (('engine_torque', 'EngineTorque'), ('gear', 'GearState'),
                           ('wheel_speeds', 'WheelLoads')):
            writer.add_topic(f'/{name}', f'tract_estimator_msgs/msg/{kind}',
                             qos=OfferedQos.SENSOR_DATA)
    with pytest.raises(BagError, match=r'/wheel_speeds has type .*WheelLoads, expected'):
        replay_offline(path, params, tmp_path / 'out.mcap')


def test_namespaced_bag_writes_namespaced_outputs(input_bag: BagFactory, tmp_path: Path,
                                                  params: TractionParams) -> None:
    """Inputs under /car1 are found, and the outputs go under /car1 too."""
    path = input_bag(namespace='/car1')
    out = tmp_path / 'out.mcap'
    summary = replay_offline(path, params, out)
    assert summary.namespace == '/car1'
    with BagReader(out) as reader:
        topics = {channel.topic for channel in reader.channels}
    assert {'/car1/wheel_loads', '/car1/traction_state', '/car1/torque_cap'} <= topics


def test_two_namespaces_need_a_choice(tmp_path: Path, params: TractionParams) -> None:
    """With inputs under two namespaces the replay asks for --namespace, then uses it."""
    path = tmp_path / 'two.mcap'
    with BagWriter(path) as writer:
        for namespace in ('/car1', '/car2'):
            for name, kind in (('engine_torque', 'EngineTorque'), ('gear', 'GearState'),
                               ('wheel_speeds', 'WheelSpeeds')):
                writer.add_topic(f'{namespace}/{name}', f'tract_estimator_msgs/msg/{kind}',
                                 qos=OfferedQos.SENSOR_DATA)
    with pytest.raises(BagError, match='--namespace'):
        replay_offline(path, params, tmp_path / 'out.mcap')
    summary = replay_offline(path, params, tmp_path / 'out.mcap',
                             settings=ReplaySettings(namespace='car2'))
    assert summary.namespace == '/car2'


def test_bag_from_plain_mcap_ros2_writer_replays(tmp_path: Path, params: TractionParams) -> None:
    """A bag written by mcap_ros2's Writer (no channel metadata) replays like our own."""
    path = tmp_path / 'foreign.mcap'
    with path.open('wb') as stream:
        writer = Ros2Writer(stream)
        schemas = {name: writer.register_msgdef(
            f'tract_estimator_msgs/msg/{kind}',
            message_definition(f'tract_estimator_msgs/msg/{kind}').text)
            for name, kind in (('engine_torque', 'EngineTorque'), ('gear', 'GearState'),
                               ('wheel_speeds', 'WheelSpeeds'))}
        for index in range(50):
            stamp = 5_000_000_000 + index * 10_000_000
            header = {'stamp': {'sec': stamp // 10**9, 'nanosec': stamp % 10**9},
                      'frame_id': 'base_link'}
            writer.write_message('/engine_torque', schemas['engine_torque'],
                                 {'header': header, 'torque_nm': 80.0}, log_time=stamp,
                                 publish_time=stamp)
            writer.write_message('/gear', schemas['gear'], {'header': header, 'gear': 2},
                                 log_time=stamp + 1, publish_time=stamp + 1)
            writer.write_message('/wheel_speeds', schemas['wheel_speeds'],
                                 {'header': header, 'front_left': 20.0, 'front_right': 20.0,
                                  'rear_left': 20.0, 'rear_right': 20.0},
                                 log_time=stamp + 2, publish_time=stamp + 2)
        writer.finish()
    summary = replay_offline(path, params, tmp_path / 'out.mcap')
    assert summary.outputs == 50
    assert summary.status_counts['ok'] == 50
    assert summary.copied_messages == 150


def test_rosbag2_directory_replays(input_bag: BagFactory, tmp_path: Path,
                                   params: TractionParams) -> None:
    """A rosbag2 directory with metadata.yaml is read through its listed files."""
    directory = tmp_path / 'recording'
    directory.mkdir()
    input_bag('recording/recording_0.mcap')
    (directory / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n'
        '  relative_file_paths:\n    - recording_0.mcap\n')
    summary = replay_offline(directory, params, tmp_path / 'out.mcap')
    assert summary.outputs == 200


def test_cli_bad_bag_exits_2_with_one_line(tract: TractRunner, tmp_path: Path) -> None:
    """The CLI reports a bad bag in one line on stderr, without a traceback, and exits 2."""
    result = tract('replay', tmp_path / 'absent.mcap', '--params', 'config/default.yaml',
                   '--out', tmp_path / 'out.mcap')
    assert result.returncode == 2
    assert result.stderr.count('\n') == 1
    assert 'absent.mcap' in result.stderr and 'Traceback' not in result.stderr


def test_cli_bad_params_exits_2(tract: TractRunner, input_bag: BagFactory,
                                tmp_path: Path) -> None:
    """A parameter-file problem from load_params is printed and exits 2."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    vehicle:\n      mass_kg: -1.0\n')
    result = tract('replay', input_bag(), '--params', bad, '--out', tmp_path / 'out.mcap')
    assert result.returncode == 2
    assert 'vehicle.mass_kg' in result.stderr and 'Traceback' not in result.stderr


def test_cli_writes_csv_plot_and_json(tract: TractRunner, repo_root: Path,
                                      tmp_path: Path) -> None:
    """--csv writes one file per topic with unit-named columns; --plot a PNG; --json parses."""
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params',
                   'config/gillespie_rwd.yaml', '--out', tmp_path / 'out.mcap',
                   '--csv', tmp_path / 'csv', '--plot', tmp_path / 'plot.png', '--json')
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary['outputs'] == 1001
    names = sorted(path.name for path in (tmp_path / 'csv').iterdir())
    assert names == ['engine_torque.csv', 'friction_estimate.csv', 'gear.csv', 'torque_cap.csv',
                     'traction_state.csv', 'truth_traction_state.csv', 'truth_wheel_loads.csv',
                     'wheel_loads.csv', 'wheel_speeds.csv']
    friction = (tmp_path / 'csv' / 'friction_estimate.csv').read_text().splitlines()[0]
    assert friction == ('log_time_ns,stamp_ns,time_s,friction_coefficient,friction_std,'
                        'lower_bound,utilization,source')
    header = (tmp_path / 'csv' / 'wheel_loads.csv').read_text().splitlines()[0]
    assert header == ('log_time_ns,stamp_ns,time_s,front_left_n,front_right_n,rear_left_n,'
                      'rear_right_n')
    assert (tmp_path / 'plot.png').read_bytes()[:4] == b'\x89PNG'


def test_sigint_leaves_a_valid_output(tract_command: list[str], tract_env: dict[str, str],
                                      input_bag: BagFactory, repo_root: Path,
                                      tmp_path: Path) -> None:
    """Ctrl-C during a long replay exits 130 and renames the finished MCAP of what it did."""
    path = input_bag('long.mcap', seconds=400.0)
    out = tmp_path / 'out.mcap'
    process = subprocess.Popen(
        [*tract_command, 'replay', str(path), '--params', 'config/default.yaml', '--out',
         str(out)], cwd=repo_root, env=tract_env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while not any(partial.stat().st_size > 1_000_000
                  for partial in tmp_path.glob('.out.mcap.*.partial')):
        assert process.poll() is None, process.communicate()
        assert not out.exists()
        assert time.monotonic() < deadline
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert 'interrupted' in stderr
    total = _message_count(path)
    written = _message_count(out)
    assert 0 < written < total * 2
    assert not list(tmp_path.glob('.*.partial'))
