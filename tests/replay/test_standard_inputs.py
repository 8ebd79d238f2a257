"""Bags written by rosbags with renamed topics and standard types replay like the native bag.

``bags/rwd_wet_open.mcap`` (the wheelspin launch) is rewritten with the rosbags library: once
in our own types under other topic names, and once with the torque as ``std_msgs/Float64``, the
gear as an ``std_msgs/Int8`` code (P/R/N/D-style: neutral 78 'N', reverse 82 'R') and the wheel
speeds as a ``sensor_msgs/JointState`` (other joints beside the wheels, the wheels in another
order, the right-hand joints turning the other way). Each is replayed with the remaps or the
``inputs.*`` that describe it, offline and through the node, and must give the native bag's
outputs: the same bytes where the conversion is exact (rad/s, N m, codes; the headerless torque
and gear are stamped with their log time, 0.2 and 0.3 ms after their header stamps, which
no timeout notices), and within :data:`UNIT_TOLERANCE` where the wheel speeds go through rpm or
km/h and back (a few ulps on each input).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.inputs import load_inputs
from tract_estimator.config.params_file import load_params
from tract_estimator.core.units import SpeedUnit, radps_per_speed_unit
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.layouts import LAYOUTS, message_values
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.messages.topics import INPUT_TOPICS, OUTPUT_TOPICS, TRUTH_TOPICS
from tract_estimator.replay import ReplaySettings, ReplaySummary, replay_offline
from tract_estimator.replay.topic_matching import TopicRemap, parse_remaps
from tract_estimator.runtime import Status

REPO = Path(__file__).resolve().parents[2]
NATIVE_BAG = REPO / 'bags' / 'rwd_wet_open.mcap'
PARAMS = REPO / 'bags' / 'gillespie_rwd_wet.yaml'
TIRE_RADIUS_M = 0.3302
"""``vehicle.tire_radius_m`` of PARAMS."""

RENAMED = {'/engine_torque': '/vehicle/engine/torque_actual',
           '/gear': '/vehicle/transmission/gear',
           '/wheel_speeds': '/vehicle/wheel_speeds'}
JOINTS = ('wheel_fl_joint', 'wheel_fr_joint', 'wheel_rl_joint', 'wheel_rr_joint')
SIGNS = (1, -1, 1, -1)
GEAR_CODES = {-1: 82, 0: 78, 1: 1, 2: 2, 3: 3, 4: 4, 5: 5}
"""Gear index -> the code the Int8 carries: 'R' and 'N' in ASCII, the forward gears as is."""
GEAR_TABLE = [f'{code}:{index}' for index, code in GEAR_CODES.items()]
TORQUE_TOPIC = '/powertrain/engine_torque'
"""Where the standard bag has the torque; a remap plays it on inputs.engine_torque.topic."""

UNIT_TOLERANCE = 1e-9
"""Largest relative (and absolute) difference of an output after rpm or km/h and back: the
inputs differ by a few ulps (2e-16 relative), which the model's smooth equations carry through;
1e-9 leaves room for the filters' sums."""

STANDARD_INPUTS = """    inputs:
      engine_torque:
        topic: /vehicle/engine/torque_actual
        type: std_msgs/msg/Float64
      gear:
        topic: vehicle/transmission/gear_code
        type: std_msgs/msg/Int8
        values: [{table}]
      wheel_speeds:
        topic: joint_states
        type: sensor_msgs/msg/JointState
        unit: {unit}
        joint_names: [{joints}]
        signs: [1, -1, 1, -1]
"""


@functools.cache
def _typestore() -> Typestore:
    """The Jazzy types of rosbags plus ours, from the installed definitions."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for type_name in sorted({*INPUT_TOPICS.values(), *OUTPUT_TOPICS.values()}):
        store.register(get_types_from_msg(message_definition(type_name).text, type_name))
    return store


@functools.cache
def _native_messages() -> tuple[tuple[str, str, int, bytes, Any], ...]:
    """Every message of the native bag: topic, type, log time, CDR bytes, decoded."""
    with BagReader(NATIVE_BAG) as reader:
        return tuple((message.channel.topic, message.channel.type_name, message.log_time_ns,
                      message.data, reader.decode(message)) for message in reader.messages())


def _write(path: Path, messages: list[tuple[str, str, int, bytes]]) -> Path:
    """A rosbag2 MCAP bag written by rosbags: (topic, type, log time, CDR) in order."""
    store = _typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections: dict[str, Any] = {}
        for topic, type_name, log_time_ns, data in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, type_name, typestore=store)
            writer.write(connections[topic], log_time_ns, data)
    return path


def write_renamed(path: Path) -> Path:
    """The native bag's messages, bytes unchanged, with the inputs under RENAMED's names."""
    return _write(path, [(RENAMED.get(topic, topic), type_name, log_time, data)
                         for topic, type_name, log_time, data, _ in _native_messages()])


def _to_unit(speed_radps: float, unit: SpeedUnit) -> float:
    """A wheel speed in ``unit``, the inverse of what the adapter does."""
    return speed_radps / radps_per_speed_unit(unit, TIRE_RADIUS_M)


def write_standard(path: Path, *, unit: SpeedUnit = SpeedUnit.RADIANS_PER_SECOND,
                   gear_codes: dict[int, int] | None = None) -> Path:
    """The native bag with the inputs in std_msgs and sensor_msgs types (see the module)."""
    store = _typestore()
    float64 = store.types['std_msgs/msg/Float64']
    int8 = store.types['std_msgs/msg/Int8']
    joint_state = store.types['sensor_msgs/msg/JointState']
    codes = GEAR_CODES if gear_codes is None else gear_codes
    messages: list[tuple[str, str, int, bytes]] = []
    for topic, type_name, log_time, data, decoded in _native_messages():
        if topic == '/engine_torque':
            value = float64(data=float(decoded.torque_nm))
            messages.append((TORQUE_TOPIC, 'std_msgs/msg/Float64', log_time,
                             bytes(store.serialize_cdr(value, 'std_msgs/msg/Float64'))))
        elif topic == '/gear':
            value = int8(data=codes[int(decoded.gear)])
            messages.append(('/vehicle/transmission/gear_code', 'std_msgs/msg/Int8', log_time,
                             bytes(store.serialize_cdr(value, 'std_msgs/msg/Int8'))))
        elif topic == '/wheel_speeds':
            speeds = [float(decoded.front_left), float(decoded.front_right),
                      float(decoded.rear_left), float(decoded.rear_right)]
            velocity = [sign * _to_unit(speed, unit) for sign, speed in zip(SIGNS, speeds,
                                                                            strict=True)]
            order = (3, 0, 2, 1)
            header = store.types['std_msgs/msg/Header'](
                stamp=store.types['builtin_interfaces/msg/Time'](
                    sec=decoded.header.stamp.sec, nanosec=decoded.header.stamp.nanosec),
                frame_id=decoded.header.frame_id)
            value = joint_state(
                header=header, name=['steering_joint', *(JOINTS[index] for index in order)],
                position=np.zeros(5), velocity=np.array(
                    [0.25, *(velocity[index] for index in order)]),
                effort=np.zeros(0))
            messages.append(('/joint_states', 'sensor_msgs/msg/JointState', log_time,
                             bytes(store.serialize_cdr(value, 'sensor_msgs/msg/JointState'))))
        else:
            messages.append((topic, type_name, log_time, data))
    return _write(path, messages)


def standard_params(path: Path, *, unit: SpeedUnit = SpeedUnit.RADIANS_PER_SECOND,
                    table: list[str] = GEAR_TABLE, joints: tuple[str, ...] = JOINTS) -> Path:
    """PARAMS with the inputs.* that describe write_standard's bag."""
    text = STANDARD_INPUTS.format(table=', '.join(f"'{entry}'" for entry in table),
                                  unit=unit.value, joints=', '.join(joints))
    path.write_text(PARAMS.read_text(encoding='utf-8').rstrip('\n') + '\n' + text,
                    encoding='utf-8')
    return path


def _replay(bag: Path, params: Path, out: Path,
            remaps: tuple[TopicRemap, ...] = ()) -> ReplaySummary:
    return replay_offline(bag, load_params(params), out, settings=ReplaySettings(
        estimator=load_settings(params), inputs=load_inputs(params), remaps=remaps))


def _outputs(path: Path) -> dict[str, list[tuple[int, bytes, tuple[Any, ...], Any]]]:
    """Each output topic's (log time, CDR, field values, decoded message)."""
    found: dict[str, list[tuple[int, bytes, tuple[Any, ...], Any]]] = {
        output.topic: [] for output in OUTPUTS}
    with BagReader(path) as reader:
        for message in reader.messages([f'/{output.topic}' for output in OUTPUTS]):
            decoded = reader.decode(message)
            values = message_values(LAYOUTS[message.channel.type_name], decoded)
            found[message.channel.topic[1:]].append((message.log_time_ns, message.data,
                                                     values, decoded))
    return found


@pytest.fixture(scope='module')
def native(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ReplaySummary]:
    """The native bag's offline replay: its output bag and summary."""
    out = tmp_path_factory.mktemp('native') / 'native.mcap'
    return out, _replay(NATIVE_BAG, PARAMS, out)


def assert_same_outputs(actual: Path, expected: Path, tolerance: float = 0.0) -> None:
    """Every output message at the same log time with the same stamp and values.

    With ``tolerance`` 0 the CDR bytes must be equal (rmw's padding of live outputs aside);
    else each float within ``tolerance``, absolute and relative, and every integer equal.
    """
    got, want = _outputs(actual), _outputs(expected)
    for topic, expected_messages in want.items():
        assert len(got[topic]) == len(expected_messages) == 1001, topic
        for (log_time, data, values, decoded), (want_time, want_data, want_values, want_msg) in (
                zip(got[topic], expected_messages, strict=True)):
            where = f'{topic} at log time {want_time}'
            assert log_time == want_time, where
            assert decoded.header.stamp.sec == want_msg.header.stamp.sec, where
            assert decoded.header.stamp.nanosec == want_msg.header.stamp.nanosec, where
            assert decoded.header.frame_id == want_msg.header.frame_id, where
            if tolerance == 0.0:
                assert data[:len(want_data)] == want_data, where
                assert set(data[len(want_data):]) <= {0} and len(data) - len(want_data) < 4
                continue
            for value, wanted in zip(values, want_values, strict=True):
                if isinstance(wanted, float) and math.isfinite(wanted):
                    assert math.isclose(value, wanted, rel_tol=tolerance,
                                        abs_tol=tolerance), f'{where}: {value} != {wanted}'
                else:
                    assert value == wanted, where


def test_the_test_bags_are_written_by_rosbags(tmp_path: Path) -> None:
    """The converted bags are rosbag2 directories of rosbags' writer, with the types named."""
    bag = write_standard(tmp_path / 'standard')
    assert (bag / 'metadata.yaml').is_file()
    (mcap,) = bag.glob('*.mcap')
    with mcap.open('rb') as stream:
        assert make_reader(stream).get_header().library.startswith('rosbags-')
    with BagReader(bag) as reader:
        types = {channel.topic: channel.type_name for channel in reader.channels}
    assert types == {TORQUE_TOPIC: 'std_msgs/msg/Float64',
                     '/vehicle/transmission/gear_code': 'std_msgs/msg/Int8',
                     '/joint_states': 'sensor_msgs/msg/JointState',
                     **{f'/{name}': type_name for name, type_name in TRUTH_TOPICS.items()}}


def test_renamed_topics_with_remaps(tmp_path: Path, native: tuple[Path, ReplaySummary]) -> None:
    """Our types under other names, played back with --remap: the native bag's outputs."""
    bag = write_renamed(tmp_path / 'renamed')
    remaps = parse_remaps(f'{renamed}:={original.lstrip("/")}'
                          for original, renamed in RENAMED.items())
    summary = _replay(bag, PARAMS, tmp_path / 'out.mcap', remaps)
    assert summary.status_counts == native[1].status_counts
    assert_same_outputs(tmp_path / 'out.mcap', native[0])


def test_renamed_topics_from_the_parameter_file(tmp_path: Path,
                                                native: tuple[Path, ReplaySummary]) -> None:
    """The same bag with inputs.<input>.topic naming the absolute topics: the same outputs."""
    bag = write_renamed(tmp_path / 'renamed')
    params = tmp_path / 'renamed.yaml'
    topics = ''.join(f'      {original[1:]}:\n        topic: {renamed}\n'
                     for original, renamed in RENAMED.items())
    params.write_text(PARAMS.read_text(encoding='utf-8').rstrip('\n') + '\n    inputs:\n'
                      + topics, encoding='utf-8')
    _replay(bag, params, tmp_path / 'out.mcap')
    assert_same_outputs(tmp_path / 'out.mcap', native[0])


@pytest.mark.parametrize(('unit', 'tolerance'), [
    (SpeedUnit.RADIANS_PER_SECOND, 0.0),
    (SpeedUnit.REVOLUTIONS_PER_MINUTE, UNIT_TOLERANCE),
    (SpeedUnit.KILOMETRES_PER_HOUR, UNIT_TOLERANCE),
])
def test_standard_types_give_the_native_outputs(tmp_path: Path,
                                                native: tuple[Path, ReplaySummary],
                                                unit: SpeedUnit, tolerance: float) -> None:
    """Float64 torque, Int8 codes and JointState: the native outputs, exactly in rad/s."""
    bag = write_standard(tmp_path / 'standard', unit=unit)
    params = standard_params(tmp_path / 'standard.yaml', unit=unit)
    summary = _replay(bag, params, tmp_path / 'out.mcap',
                      parse_remaps([f'{TORQUE_TOPIC}:=/vehicle/engine/torque_actual']))
    assert summary.status_counts == native[1].status_counts
    assert summary.input_messages == native[1].input_messages
    assert_same_outputs(tmp_path / 'out.mcap', native[0], tolerance)


def test_standard_types_through_the_node(tmp_path: Path, native: tuple[Path, ReplaySummary],
                                         ros_env: dict[str, str]) -> None:
    """Through the node (--live): the player publishes the standard types, the node adapts."""
    from tract_estimator.replay.live import replay_live

    bag = write_standard(tmp_path / 'standard')
    params = standard_params(tmp_path / 'standard.yaml')
    result = replay_live(bag, params, tmp_path / 'live.mcap', env=ros_env,
                         remaps=parse_remaps([f'{TORQUE_TOPIC}:=/vehicle/engine/torque_actual']))
    assert result.node_exit_code == 0, result.node_output
    assert result.summary.status_counts == native[1].status_counts
    assert_same_outputs(tmp_path / 'live.mcap', native[0])


def test_a_gear_code_not_in_the_table_is_invalid_not_fatal(
        tmp_path: Path, native: tuple[Path, ReplaySummary]) -> None:
    """Second gear as code 50, which the table lacks: native outputs, then INVALID, STALE."""
    bag = write_standard(tmp_path / 'standard', gear_codes={**GEAR_CODES, 2: 50})
    params = standard_params(tmp_path / 'standard.yaml')
    summary = _replay(bag, params, tmp_path / 'out.mcap',
                      parse_remaps([f'{TORQUE_TOPIC}:=/vehicle/engine/torque_actual']))
    shift_ns = next(log_time for topic, _, log_time, _, decoded in _native_messages()
                    if topic == '/gear' and decoded.gear == 2)
    got = _outputs(tmp_path / 'out.mcap')['traction_state']
    want = _outputs(native[0])['traction_state']
    assert len(got) == len(want) == summary.outputs
    before = [index for index, (log_time, *_) in enumerate(want) if log_time < shift_ns]
    assert 0 < len(before) < len(want)
    assert [got[index][1] for index in before] == [want[index][1] for index in before]
    # INVALID while first gear, the last accepted, is younger than estimator.gear_timeout_s,
    # then STALE: the table never gives a gear again.
    after = [Status(decoded.status) for _, _, _, decoded in got[len(before):]]
    invalid = after.count(Status.INVALID)
    assert invalid > 0 and after == [Status.INVALID] * invalid + [Status.STALE] * (
        len(after) - invalid)
    assert summary.status_counts['invalid'] == invalid


def test_a_joint_missing_from_the_messages_is_invalid_not_fatal(tmp_path: Path) -> None:
    """A joint name the JointStates lack: every wheel-speed message answered, none OK."""
    bag = write_standard(tmp_path / 'standard')
    params = standard_params(tmp_path / 'standard.yaml',
                             joints=(*JOINTS[:3], 'rear_right_wheel'))
    summary = _replay(bag, params, tmp_path / 'out.mcap',
                      parse_remaps([f'{TORQUE_TOPIC}:=/vehicle/engine/torque_actual']))
    assert summary.outputs == 1001
    assert summary.status_counts['ok'] == 0
    assert summary.status_counts['invalid'] + summary.status_counts['stale'] == 1001


@pytest.mark.parametrize(('prepare', 'match'), [
    (lambda params: (params, ()),
     r'no /vehicle/engine/torque_actual topic of type std_msgs/msg/Float64 '
     r'\(inputs.engine_torque.topic\)'),
    (lambda params: (params, parse_remaps(['/nowhere:=/vehicle/engine/torque_actual'])),
     r'--remap /nowhere:=/vehicle/engine/torque_actual: the bag has no such topic'),
    (lambda params: (params, parse_remaps([f'{TORQUE_TOPIC}:=/vehicle/engine/torque_actual',
                                           '/joint_states:=/vehicle/engine/torque_actual'])),
     r'/joint_states \(played as /vehicle/engine/torque_actual\) has type '
     r'sensor_msgs/msg/JointState, expected std_msgs/msg/Float64'),
    (lambda params: (PARAMS, parse_remaps(['/joint_states:=/wheel_speeds'])),
     r'/joint_states \(played as /wheel_speeds\) has type sensor_msgs/msg/JointState, '
     r'expected tract_estimator_msgs/msg/WheelSpeeds \(inputs.wheel_speeds.type\)'),
])
def test_inputs_that_do_not_match_are_one_error(
        tmp_path: Path, prepare: Callable[[Path], tuple[Path, tuple[TopicRemap, ...]]],
        match: str) -> None:
    """A missing topic, a remap of a topic the bag lacks, a type that is not the input's."""
    bag = write_standard(tmp_path / 'standard')
    params, remaps = prepare(standard_params(tmp_path / 'standard.yaml'))
    with pytest.raises(BagError, match=match):
        _replay(bag, params, tmp_path / 'out.mcap', remaps)
    assert not (tmp_path / 'out.mcap').exists()


def test_two_topics_for_one_input_are_refused(tmp_path: Path) -> None:
    """Two bag topics playing as one input: an error that says to remap one away."""
    messages = [(topic, type_name, log_time, data)
                for topic, type_name, log_time, data, _ in _native_messages()]
    backup = [('/backup/engine_torque', type_name, log_time, data)
              for topic, type_name, log_time, data in messages if topic == '/engine_torque']
    bag = _write(tmp_path / 'two', messages + backup)
    _replay(bag, PARAMS, tmp_path / 'ok.mcap')
    with pytest.raises(BagError, match=r'several topics play as engine_torque '
                                       r'\(/backup/engine_torque, /engine_torque\); rename'):
        _replay(bag, PARAMS, tmp_path / 'out.mcap',
                parse_remaps(['/backup/engine_torque:=/engine_torque']))


@pytest.mark.parametrize(('text', 'message'), [
    ('/a/b', "--remap '/a/b': must be FROM:=TO"),
    ('/a:=b c', "--remap '/a:=b c': 'b c' is not a ROS topic name"),
    ('~/a:=/b', "--remap '~/a:=/b': '~/a' is not a ROS topic name"),
])
def test_malformed_remaps(text: str, message: str) -> None:
    """A remap that is not FROM:=TO with two topic names is one line."""
    with pytest.raises(ValueError, match='^' + message.replace('(', r'\(')):
        parse_remaps([text])


def test_remaps_resolve_relative_names_in_the_root() -> None:
    """FROM and TO given relative are taken in /, as ros2 bag play does; a repeated FROM fails."""
    assert parse_remaps(['vehicle/torque:=engine_torque']) == (
        TopicRemap('/vehicle/torque', '/engine_torque'),)
    with pytest.raises(ValueError, match='remapped more than once'):
        parse_remaps(['/a:=/b', 'a:=/c'])


def test_tract_replay_command_line(tract: Callable[..., Any], tmp_path: Path) -> None:
    """The command with --remap and inputs.*: the native summary; bad ones exit 2, one line."""
    bag = write_standard(tmp_path / 'standard')
    params = standard_params(tmp_path / 'standard.yaml')
    done = tract('replay', bag, '--params', params, '--out', tmp_path / 'out.mcap',
                 '--remap', f'{TORQUE_TOPIC}:=/vehicle/engine/torque_actual')
    assert done.returncode == 0, done.stderr
    assert 'inputs 1001 engine_torque, 101 gear, 1001 wheel_speeds' in done.stdout
    reference = tract('replay', NATIVE_BAG, '--params', PARAMS, '--out',
                      tmp_path / 'native.mcap')
    assert reference.returncode == 0, reference.stderr
    assert done.stdout.splitlines()[2:] == reference.stdout.splitlines()[2:]
    bad = tract('replay', bag, '--params', params, '--out', tmp_path / 'bad.mcap',
                '--remap', 'oops')
    assert bad.returncode == 2
    assert bad.stderr.strip() == "tract replay: --remap 'oops': must be FROM:=TO, e.g. " \
                                 '/vehicle/engine/torque_actual:=engine_torque'
    unknown = tmp_path / 'unknown.yaml'
    unknown.write_text(params.read_text(encoding='utf-8').replace(
        'sensor_msgs/msg/JointState', 'sensor_msgs/msg/Imu'), encoding='utf-8')
    refused = tract('replay', bag, '--params', unknown, '--out', tmp_path / 'bad.mcap')
    assert refused.returncode == 2
    assert "inputs.wheel_speeds.type = 'sensor_msgs/msg/Imu': must be one of" in refused.stderr
    assert not (tmp_path / 'bad.mcap').exists()

