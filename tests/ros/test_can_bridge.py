"""The CAN bridge: a virtual bus into the estimator process, diagnostics, its own process."""

from __future__ import annotations

import functools
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from tract_estimator_msgs.msg import EngineTorque, GearState, TorqueCap, TractionState, WheelSpeeds

from tests.can.cars import TIRE_RADIUS_M, Car, DriveMessage, drive_frames, read_drive, toyota
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.ros.can_bridge import BridgeConfigurationError, CanBridgeNode
from tract_estimator.runtime import Estimator, GearSample, TorqueSample, WheelSpeedSample

from .harness import REPO_ROOT, RWD_CONFIG, Ros, stop_at_random_early_times, wait_until

PROCESS_TIMEOUT_S = 20.0
STEP_TIMEOUT_S = 10.0
"""Longest wait for one message in the lock-step test (generous: the machine may be busy)."""


def _ns(message: Any) -> int:
    return int(message.header.stamp.sec) * 1_000_000_000 + int(message.header.stamp.nanosec)


def _environment(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get('PYTHONPATH')]))
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _command(script: str, module: str) -> list[str]:
    found = shutil.which(script)
    return [found] if found else [sys.executable, '-m', module]


def _stop(process: subprocess.Popen[str], signum: int = signal.SIGINT) -> tuple[int, str]:
    process.send_signal(signum)
    try:
        output, _ = process.communicate(timeout=10.0)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
        pytest.fail(f'process did not exit within 10 s of signal {signum}:\n{output}')
    return process.returncode, output


@dataclass
class Listener:
    """A node that records what the bridge and the estimator publish."""

    node: Node
    torque: list[EngineTorque] = field(default_factory=list)
    gear: list[GearState] = field(default_factory=list)
    speeds: list[WheelSpeeds] = field(default_factory=list)
    torque_cap: list[TorqueCap] = field(default_factory=list)
    traction_state: list[TractionState] = field(default_factory=list)
    diagnostics: list[DiagnosticStatus] = field(default_factory=list)

    def __post_init__(self) -> None:
        """Subscribe to the inputs (sensor data) and the outputs (reliable, deep)."""
        node = self.node
        reliable = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.subscriptions = [
            node.create_subscription(EngineTorque, 'engine_torque', self.torque.append,
                                     QoSProfile(depth=1000,
                                                reliability=qos_profile_sensor_data.reliability)),
            node.create_subscription(GearState, 'gear', self.gear.append,
                                     QoSProfile(depth=1000,
                                                reliability=qos_profile_sensor_data.reliability)),
            node.create_subscription(WheelSpeeds, 'wheel_speeds', self.speeds.append,
                                     QoSProfile(depth=1000,
                                                reliability=qos_profile_sensor_data.reliability)),
        ]
        self.output_subscriptions = [
            node.create_subscription(TorqueCap, 'torque_cap', self.torque_cap.append, reliable),
            node.create_subscription(TractionState, 'traction_state',
                                     self.traction_state.append, reliable),
        ]
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def _on_diagnostics(self, message: DiagnosticArray) -> None:
        self.diagnostics.extend(message.status)

    def outputs_for(self, stamp_ns: int) -> tuple[TorqueCap, TractionState] | None:
        """The estimator's cap and state stamped ``stamp_ns``, once both arrived."""
        caps = [msg for msg in list(self.torque_cap) if _ns(msg) == stamp_ns]
        states = [msg for msg in list(self.traction_state) if _ns(msg) == stamp_ns]
        return (caps[-1], states[-1]) if caps and states else None

    def status(self, name: str, predicate: Callable[[DiagnosticStatus], bool]
               ) -> DiagnosticStatus | None:
        """The latest diagnostic status called ``name`` that satisfies ``predicate``."""
        for status in reversed(list(self.diagnostics)):
            if status.name == name and predicate(status):
                return status
        return None


def _bridge(ros: Ros, tmp_path: Path, car: Car, *, channel: str, namespace: str = '',
            extra: list[Parameter] | None = None) -> CanBridgeNode:
    dbc, signal_map = car.write_files(tmp_path)
    overrides = [
        Parameter('can.interface', value='virtual'), Parameter('can.channel', value=channel),
        Parameter('can.dbc_file', value=str(dbc)),
        Parameter('can.map_file', value=str(signal_map)),
        Parameter('vehicle.tire_radius_m', value=TIRE_RADIUS_M), *(extra or [])]
    return CanBridgeNode(namespace=namespace or None, context=ros.context,
                         parameter_overrides=overrides)


def _cycles(drive: list[DriveMessage]) -> Iterator[list[DriveMessage]]:
    """The drive in cycles: the torque and gear messages before a wheel-speed one, and it."""
    cycle: list[DriveMessage] = []
    for message in drive:
        cycle.append(message)
        if message.input == 'wheel_speeds':
            yield cycle
            cycle = []


def _has_speeds(listener: Listener, count: int) -> bool:
    return len(listener.speeds) >= count


def _has_outputs(listener: Listener, stamp_ns: int) -> bool:
    return listener.outputs_for(stamp_ns) is not None


def _margins(listener: Listener, speeds: list[WheelSpeeds]) -> list[float]:
    found = (listener.outputs_for(_ns(message)) for message in speeds)
    return [outputs[1].margin for outputs in found if outputs is not None]


def _frames_of(car: Car, messages: list[DriveMessage]) -> list[can.Message]:
    return list(drive_frames(car, messages))


def test_bridge_over_a_virtual_bus_feeds_the_estimator_process(
        ros: Ros, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Frames in, the node process's outputs out: equal to the estimator run offline."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = ros.domain_id
    namespace = f'/can{os.getpid()}'
    channel = f'bridge-e2e-{os.getpid()}'
    car = toyota()
    estimator = subprocess.Popen(
        [*_command('tract_estimator_node', 'tract_estimator.ros.node'), '--ros-args', '-r',
         f'__ns:={namespace}', '--params-file', str(RWD_CONFIG)],
        env=_environment(domain), cwd=REPO_ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    bus: can.BusABC | None = None
    try:
        ros.init()
        bridge = _bridge(ros, tmp_path, car, channel=channel, namespace=namespace)
        listener = Listener(Node('listener', namespace=namespace, context=ros.context))
        ros.spin(bridge, listener.node)
        publishers = [bridge._torque_pub, bridge._gear_pub, bridge._speeds_pub]
        assert wait_until(lambda: all(pub.get_subscription_count() >= 2 for pub in publishers)
                          and all(sub.get_publisher_count() >= 1
                                  for sub in listener.output_subscriptions),
                          PROCESS_TIMEOUT_S), estimator.poll()
        bus = can.Bus(interface='virtual', channel=channel)
        drive = read_drive(seconds=1.6)  # the launch, through the wheelspin at 1.5 s
        # Best effort drops what a reader gets before it has matched the writer: send the
        # first cycle until the estimator answers it with all three inputs (status OK).
        first = _frames_of(car, next(_cycles(drive)))
        deadline = time.monotonic() + PROCESS_TIMEOUT_S
        while not any(state.status == 0 for state in list(listener.traction_state)):
            assert time.monotonic() < deadline, 'the estimator process never answered'
            assert estimator.poll() is None
            for frame in first:
                bus.send(frame)
            time.sleep(0.05)
        time.sleep(0.2)  # let the last answers of the warm-up arrive before counting
        warm_up = (len(listener.torque), len(listener.gear), len(listener.speeds))
        sent = {'engine_torque': warm_up[0], 'gear': warm_up[1]}
        for index, cycle in enumerate(_cycles(drive), start=warm_up[2]):
            assert estimator.poll() is None
            *before, wheels = cycle
            for message in before:
                sent[message.input] += 1
            for frame in _frames_of(car, before):
                bus.send(frame)
            # Lock-step: the torque and gear reach every subscriber before the wheel speeds.
            assert wait_until(lambda: len(listener.torque) >= sent['engine_torque']
                              and len(listener.gear) >= sent['gear'], STEP_TIMEOUT_S)
            for frame in _frames_of(car, [wheels]):
                bus.send(frame)
            assert wait_until(functools.partial(_has_speeds, listener, index + 1),
                              STEP_TIMEOUT_S)
            stamp_ns = _ns(listener.speeds[index])
            assert wait_until(functools.partial(_has_outputs, listener, stamp_ns),
                              STEP_TIMEOUT_S), f'no estimator output for cycle {index}'
    finally:
        if bus is not None:
            bus.shutdown()
        code, output = _stop(estimator)
    assert code == 0, output

    del listener.torque[:warm_up[0]], listener.gear[:warm_up[1]], listener.speeds[:warm_up[2]]
    # The bridge's values: within half the DBC resolution of the drive's.
    native = {name: [message for message in drive if message.input == name]
              for name in ('engine_torque', 'gear', 'wheel_speeds')}
    assert [msg.gear for msg in listener.gear] == [message.value for message in native['gear']]
    for torque, message in zip(listener.torque, native['engine_torque'], strict=True):
        assert isinstance(message.value, float)
        assert abs(torque.torque_nm - message.value) <= car.torque_resolution_nm / 2 * (1 + 1e-9)
    for speeds, message in zip(listener.speeds, native['wheel_speeds'], strict=True):
        assert isinstance(message.value, tuple)
        got = (speeds.front_left, speeds.front_right, speeds.rear_left, speeds.rear_right)
        for speed, want in zip(got, message.value, strict=True):
            assert abs(speed - want) <= car.speed_resolution_radps / 2 * (1 + 1e-9)

    # The estimator process's outputs: what the estimator gives offline on the same inputs.
    offline = Estimator(load_params(RWD_CONFIG), load_settings(RWD_CONFIG))
    torques, gears = iter(listener.torque), iter(listener.gear)
    states = 0
    for cycle, speeds in zip(_cycles(drive), listener.speeds, strict=True):
        for message in cycle[:-1]:
            if message.input == 'engine_torque':
                torque = next(torques)
                offline.on_engine_torque(TorqueSample(_ns(torque), torque.torque_nm))
            else:
                gear = next(gears)
                offline.on_gear(GearSample(_ns(gear), gear.gear))
        expected = offline.on_wheel_speeds(WheelSpeedSample(_ns(speeds), (
            speeds.front_left, speeds.front_right, speeds.rear_left, speeds.rear_right)))
        outputs = listener.outputs_for(_ns(speeds))
        assert outputs is not None
        cap, state = outputs
        assert state.status == int(expected.status)
        record = expected.record
        for actual, wanted in ((state.margin, record.margin),
                               (state.drive_force_n, record.drive_force_n),
                               (state.traction_limit_n, record.traction_limit_n),
                               (state.speed_mps, record.speed_mps),
                               (state.accel_mps2, record.accel_mps2),
                               (cap.max_torque_nm, record.torque_cap_nm)):
            assert math.isclose(actual, wanted, rel_tol=1e-12, abs_tol=1e-9)
        assert cap.active == record.cap_active
        states += 1
    assert states == len(native['wheel_speeds']) == 161
    assert min(_margins(listener, listener.speeds)) < 0.0  # the launch is beyond the limit


def _diagnostic_value(status: DiagnosticStatus, key: str) -> str:
    values = {item.key: item.value for item in status.values}
    return values[key]


def test_diagnostics_report_fresh_signals_then_problems_then_stale(
        ros: Ros, tmp_path: Path) -> None:
    """OK while every signal is fresh; WARN for decode errors; WARN when the frames stop."""
    car = toyota()
    ros.init()
    channel = f'bridge-diag-{os.getpid()}'
    bridge = _bridge(ros, tmp_path, car, channel=channel, extra=[
        Parameter('diagnostics.period_s', value=0.1),
        Parameter('can.signal_timeout_s', value=0.5)])
    listener = Listener(Node('listener', context=ros.context))
    ros.spin(bridge, listener.node)
    name = f'{bridge.get_fully_qualified_name()}: CAN inputs'
    bus = can.Bus(interface='virtual', channel=channel)
    try:
        full_set = _frames_of(car, next(_cycles(read_drive(seconds=0.1))))

        def sending(predicate: Callable[[DiagnosticStatus], bool]) -> bool:
            deadline = time.monotonic() + STEP_TIMEOUT_S
            while time.monotonic() < deadline:
                for frame in full_set:
                    bus.send(frame)
                time.sleep(0.02)
                if listener.status(name, predicate) is not None:
                    return True
            return False

        assert sending(lambda status: status.level == DiagnosticStatus.OK)
        ok = listener.status(name, lambda status: status.level == DiagnosticStatus.OK)
        assert ok is not None
        assert ok.hardware_id == f'virtual:{channel}'
        assert 'every mapped signal within 0.5 s' in ok.message
        assert _diagnostic_value(ok, 'stale signals') == '0'

        short = can.Message(arbitration_id=0xAA, is_extended_id=False, data=bytes(2))
        unknown = can.Message(arbitration_id=0x7E8, is_extended_id=False, data=bytes(8))
        for frame in (short, unknown, unknown):
            bus.send(frame)
        assert sending(lambda status: status.level == DiagnosticStatus.WARN
                       and 'decode error' in status.message)
        warned = listener.status(name, lambda status: 'decode error' in status.message)
        assert warned is not None
        assert _diagnostic_value(warned, 'unknown frames') == '2'
        assert _diagnostic_value(warned, 'decode errors') == '1'
        assert 'WHEEL_SPEEDS (0xAA), 2 bytes' in _diagnostic_value(warned, 'last decode error')

        # The frames stop: every signal goes stale.
        assert wait_until(lambda: listener.status(
            name, lambda status: 'stale signals: GAS_PEDAL.ETQREAL' in status.message
            and status.level == DiagnosticStatus.WARN) is not None, STEP_TIMEOUT_S)
    finally:
        bus.shutdown()


def test_a_frame_that_fails_is_counted_and_reading_goes_on(ros: Ros, tmp_path: Path) -> None:
    """An exception while handling a frame: ERROR in diagnostics, later frames still published."""
    car = toyota()
    ros.init()
    channel = f'bridge-fail-{os.getpid()}'
    bridge = _bridge(ros, tmp_path, car, channel=channel,
                     extra=[Parameter('diagnostics.period_s', value=0.1)])
    listener = Listener(Node('listener', context=ros.context))
    ros.spin(bridge, listener.node)
    decoder = bridge._decoder
    original = decoder.feed
    calls: list[int] = []

    def fail_once(**frame: Any) -> list[Any]:
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError('decoder broke')
        return original(**frame)

    decoder.feed = fail_once  # type: ignore[method-assign]
    bus = can.Bus(interface='virtual', channel=channel)
    try:
        wheels = [frame for frame in _frames_of(car, read_drive(seconds=0.05))
                  if frame.arbitration_id == 0xAA]
        for frame in wheels:
            bus.send(frame)
        assert wait_until(lambda: len(listener.speeds) == len(wheels) - 1, STEP_TIMEOUT_S)
        name = f'{bridge.get_fully_qualified_name()}: CAN inputs'
        assert wait_until(lambda: listener.status(
            name, lambda status: status.level == DiagnosticStatus.ERROR
            and '1 frame(s) failed' in status.message) is not None, STEP_TIMEOUT_S)
        assert bridge._reader.is_alive()
    finally:
        bus.shutdown()


def _bridge_command(tmp_path: Path, *extra: str) -> list[str]:
    dbc, signal_map = toyota().write_files(tmp_path)
    return [*_command('tract_can_bridge', 'tract_estimator.ros.can_bridge'), '--ros-args',
            '--params-file', str(RWD_CONFIG), '-p', 'can.interface:=virtual',
            '-p', f'can.dbc_file:={dbc}', '-p', f'can.map_file:={signal_map}', *extra]


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_bridge_process_reports_stale_signals_and_stops_cleanly(
        ros: Ros, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, signum: int) -> None:
    """As its own process: /diagnostics WARN (nothing on its bus yet); the signal: exit 0."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = ros.domain_id
    namespace = f'/cbp{os.getpid()}'
    process = subprocess.Popen(
        [*_bridge_command(tmp_path, '-r', f'__ns:={namespace}', '-p',
                          'diagnostics.period_s:=0.2')],
        env=_environment(domain), cwd=REPO_ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    try:
        ros.init()
        listener = Listener(Node('listener', context=ros.context))
        ros.spin(listener.node)
        name = f'{namespace}/tract_can_bridge: CAN inputs'
        assert wait_until(lambda: listener.status(
            name, lambda status: status.level == DiagnosticStatus.WARN) is not None,
            PROCESS_TIMEOUT_S), process.poll()
        status = listener.status(name, lambda status: True)
        assert status is not None
        assert 'stale signals: GAS_PEDAL.ETQREAL (never)' in status.message
        assert _diagnostic_value(status, 'frames') == '0'
    finally:
        code, output = _stop(process, signum)
    assert code == 0, output
    assert 'Traceback' not in output


@pytest.mark.parametrize(('extra', 'expected'), [
    pytest.param(['-p', "can.map_file:=''"], "can.map_file = '': must name a file",
                 id='no-map'),
    pytest.param(['-p', 'can.interface:=no_such_interface'],
                 "can.interface = 'no_such_interface', can.channel = 'can0': cannot open the bus",
                 id='unknown-interface'),
    pytest.param(['-p', 'can.signal_timeout_s:=1'],
                 'can.signal_timeout_s = 1: must be of type float (write it with a decimal point',
                 id='integer-for-double'),
])
def test_unusable_configuration_exits_1_naming_the_problem(
        tmp_path: Path, extra: list[str], expected: str, ros_domain_id: int) -> None:
    """Missing files, an interface python-can lacks, a mistyped value: exit 1, one reason."""
    result = subprocess.run(_bridge_command(tmp_path, *extra), capture_output=True, text=True,
                            timeout=PROCESS_TIMEOUT_S, env=_environment(ros_domain_id),
                            cwd=REPO_ROOT, check=False)
    assert result.returncode == 1, result.stdout + result.stderr
    output = result.stdout + result.stderr
    assert expected in output
    assert 'Traceback' not in output


def test_bad_map_stops_the_bridge_naming_map_and_key(tmp_path: Path, ros_domain_id: int) -> None:
    """The map is checked against the DBC at start: exit 1 with the map's one-line error."""
    command = _bridge_command(tmp_path)
    map_path = tmp_path / 'toyota_map.yaml'
    map_path.write_text(map_path.read_text(encoding='utf-8').replace('S6: 6', 'S9: 9'),
                        encoding='utf-8')
    result = subprocess.run(command, capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S,
                            env=_environment(ros_domain_id), cwd=REPO_ROOT, check=False)
    assert result.returncode == 1
    assert (f"{map_path}: gear.values.S9: 'S9' is not a value name of GEAR_PACKET.SPORT_GEAR"
            in result.stdout + result.stderr)


@pytest.mark.parametrize('command', [
    pytest.param([sys.executable, '-m', 'tract_estimator.cli.main', 'can-bridge', '--help'],
                 id='tract-can-bridge'),
    pytest.param([*_command('tract_can_bridge', 'tract_estimator.ros.can_bridge'), '--help'],
                 id='console-script')])
def test_help_describes_topics_and_parameters(command: list[str], ros_domain_id: int) -> None:
    """``tract can-bridge --help`` and the console script list topics and parameters."""
    result = subprocess.run(command, capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S,
                            env=_environment(ros_domain_id), cwd=REPO_ROOT, check=False)
    assert result.returncode == 0, result.stderr
    for text in ('tract_can_bridge', 'engine_torque', 'wheel_speeds', '/diagnostics',
                 'can.interface', 'can.channel', 'can.bitrate', 'can.dbc_file', 'can.map_file',
                 'can.signal_timeout_s', 'vehicle.tire_radius_m', 'diagnostics.period_s'):
        assert text in result.stdout


@pytest.mark.skipif(not Path('/proc/self/status').exists(), reason='needs /proc')
def test_stop_signals_while_the_bridge_starts_exit_cleanly(tmp_path: Path,
                                                           ros_domain_id: int) -> None:
    """SIGINT and SIGTERM at random times of the bridge's start-up: exit 0, no traceback.

    Times start once the entry point has installed its stop handler (its first statement); the
    console script and ``python -m`` are both tried.
    """
    command = _bridge_command(tmp_path)
    ros_args = command[command.index('--ros-args'):]
    commands = [command, command,
                [sys.executable, '-m', 'tract_estimator.ros.can_bridge', *ros_args],
                [sys.executable, '-m', 'tract_estimator.ros.can_bridge', *ros_args]]
    outcomes = stop_at_random_early_times(commands, _environment(ros_domain_id), trials=8,
                                          seed=15, max_delay_s=1.0,
                                          timeout_s=PROCESS_TIMEOUT_S)
    assert any('while starting' in output for *_rest, output in outcomes), outcomes


_START_UP_FAULTS = {
    # rclpy's signal thread wins the race: the context is shut down under the constructor.
    'context-shut-down': (
        'original = NODE.__init__\n'
        'def init(self, *args, **kwargs):\n'
        '    rclpy.shutdown()\n'
        '    original(self, *args, **kwargs)\n'
        'NODE.__init__ = init\n', 0, ''),
    # An rclpy without the start-up overrides' attribute: one line, exit 1.
    'rclpy-changed': (
        "parameters.OVERRIDES_ATTRIBUTE = '_gone_in_a_future_rclpy'\n", 1,
        'Node._gone_in_a_future_rclpy is not a mapping of Parameter (found NoneType)'),
}


@pytest.mark.parametrize('program', ['node', 'bridge'])
@pytest.mark.parametrize('fault', sorted(_START_UP_FAULTS))
def test_start_up_faults_end_the_process_in_one_line(tmp_path: Path, ros_domain_id: int,
                                                     program: str, fault: str) -> None:
    """Node and bridge alike: a context shut down while building, or a changed rclpy."""
    patch, expected_code, expected_line = _START_UP_FAULTS[fault]
    command = _bridge_command(tmp_path)
    arguments = (['tract_estimator_node', '--ros-args', '--params-file', str(RWD_CONFIG)]
                 if program == 'node' else ['tract_can_bridge', *command[
                     command.index('--ros-args'):]])
    module, node_class = (('tract_estimator.ros.node', 'TractEstimatorNode') if program == 'node'
                          else ('tract_estimator.ros.can_bridge', 'CanBridgeNode'))
    script = tmp_path / 'start.py'
    script.write_text(
        'import sys\nimport rclpy\nimport tract_estimator.ros.parameters as parameters\n'
        f'import {module} as program\nNODE = program.{node_class}\n{patch}'
        f'sys.exit(program.main({arguments!r}))\n', encoding='utf-8')
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            timeout=PROCESS_TIMEOUT_S, env=_environment(ros_domain_id),
                            cwd=REPO_ROOT, check=False)
    output = result.stdout + result.stderr
    assert result.returncode == expected_code, output
    assert 'Traceback' not in output, output
    if expected_line:
        assert len([line for line in output.splitlines() if expected_line in line]) == 1, output


def test_bridge_publishes_where_the_shared_file_points_the_estimator(ros: Ros,
                                                                    tmp_path: Path) -> None:
    """inputs.<input>.topic of the shared parameter file: the bridge publishes there."""
    car = toyota()
    ros.init()
    channel = f'bridge-topics-{os.getpid()}'
    bridge = _bridge(ros, tmp_path, car, channel=channel, extra=[
        Parameter('inputs.wheel_speeds.topic', value='/vehicle/wheel_speeds_in'),
        Parameter('inputs.gear.topic', value='transmission/gear')])
    topics = {topic for topic, _types in bridge.get_publisher_names_and_types_by_node(
        bridge.get_name(), bridge.get_namespace())}
    assert {'/vehicle/wheel_speeds_in', '/transmission/gear', '/engine_torque'} <= topics
    assert '/wheel_speeds' not in topics and '/gear' not in topics
    bridge.destroy_node()


def test_bridge_refuses_an_input_type_it_does_not_publish(ros: Ros, tmp_path: Path) -> None:
    """inputs.engine_torque.type Float64 in the shared file: one problem naming it, no start."""
    ros.init()
    with pytest.raises(BridgeConfigurationError, match=(
            r"inputs.engine_torque.type = 'std_msgs/msg/Float64': the CAN bridge publishes "
            r"the estimator's own tract_estimator_msgs/msg/EngineTorque")):
        _bridge(ros, tmp_path, toyota(), channel=f'bridge-type-{os.getpid()}', extra=[
            Parameter('inputs.engine_torque.type', value='std_msgs/msg/Float64')])
