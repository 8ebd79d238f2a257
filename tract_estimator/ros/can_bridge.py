"""The ``tract_can_bridge`` node: the estimator's inputs from a live CAN bus.

It reads frames from a python-can bus (``socketcan`` on a vehicle, ``virtual`` in tests),
decodes them with the DBC through the signal map that ``tract import-can`` uses, and publishes
``engine_torque``, ``gear`` and ``wheel_speeds`` (relative names, sensor-data QoS, as the
estimator subscribes to them), each stamped with the node clock at receipt of its frame. A
``/diagnostics`` report counts frames, unknown frames, decode errors and stale signals.

The bus is read on a thread of its own, which decodes and publishes under a lock; nothing it
meets escapes it: bus errors and failures are counted and reported. Run it as
``tract_can_bridge``, ``tract can-bridge`` or ``python -m tract_estimator.ros.can_bridge``,
each followed by ``--ros-args ...``; ``docs/inputs.md`` describes it.
"""

from __future__ import annotations

if __name__ == '__main__':  # python -m tract_estimator.ros.can_bridge: stop signals first
    from tract_estimator.ros import stop_signals as _early_stop_signals

    _early_stop_signals.install('tract_can_bridge', 0)

import argparse
import copy
import os
import sys
import threading
import traceback
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import can
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Header
from tract_estimator_msgs.msg import EngineTorque, GearState, WheelSpeeds

from tract_estimator.can import (
    CanInputError,
    InputDecoder,
    SignalMap,
    TireRadius,
    load_database,
    load_signal_map,
)
from tract_estimator.can.database import one_line
from tract_estimator.config.inputs import inputs_from_flat
from tract_estimator.core.errors import ParameterError
from tract_estimator.messages.topics import INPUT_TOPICS
from tract_estimator.ros.can_bridge_diagnostics import BridgeDiagnostics, BridgeSnapshot
from tract_estimator.ros.executors import run_node, run_until_stopped
from tract_estimator.ros.node_base import TypedNode
from tract_estimator.ros.parameters import given_parameters, plain_value
from tract_estimator.runtime import GearSample, InputName, TorqueSample, WheelSpeedSample

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from tract_estimator.can import InputSample

NODE_NAME = 'tract_can_bridge'

PUBLISH_QOS = qos_profile_sensor_data
"""QoS of the three inputs: sensor data (best effort, volatile), what the estimator expects."""

DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
"""QoS of ``/diagnostics``: reliable, keep last 10 (as diagnostic_updater)."""

RECEIVE_TIMEOUT_S = 0.1
"""Longest wait of one bus read: how soon the reader thread sees a stop request [s]."""

BUS_ERROR_PAUSE_S = 0.5
"""Pause after a failed bus read, so that a bus gone down is not polled in a tight loop [s]."""

ERROR_LOG_THROTTLE_S = 5.0
"""Least time between two logs of bus or frame errors [s]; all are counted."""

_NS_PER_S = 1_000_000_000


@dataclass(frozen=True, slots=True)
class BridgeParameter:
    """One ROS parameter of the bridge."""

    name: str
    default: str | int | float
    description: str
    range: tuple[float, float] | None = None


BRIDGE_PARAMETERS: tuple[BridgeParameter, ...] = (
    BridgeParameter('can.interface', 'socketcan',
                    "python-can interface: 'socketcan' on a vehicle, 'virtual' in tests, or "
                    'any other python-can knows'),
    BridgeParameter('can.channel', 'can0', "bus channel, e.g. 'can0' (socketcan)"),
    BridgeParameter('can.bitrate', 0,
                    'bit rate [bit/s] handed to the interface; 0 leaves it as configured '
                    '(socketcan: set it with ip link)', (0, 8_000_000)),
    BridgeParameter('can.dbc_file', '', 'the CAN database (DBC) of the car (required)'),
    BridgeParameter('can.map_file', '',
                    'the signal map, as for tract import-can (required; docs/inputs.md)'),
    BridgeParameter('can.signal_timeout_s', 0.5,
                    'a mapped signal not seen for longer is reported stale (WARN) [s]',
                    (0.001, 3600.0)),
    BridgeParameter('vehicle.tire_radius_m', 0.0,
                    'tire radius for wheel speeds in km/h, m/s or mph [m]; 0.0: the map '
                    "sets it (the vehicle's parameter file sets it when given)", (0.0, 5.0)),
    BridgeParameter('diagnostics.period_s', 1.0,
                    'period of the /diagnostics report [s] (node clock)', (0.01, 3600.0)),
)
"""Every parameter the bridge declares, in the order ``--help`` lists them."""


class BridgeConfigurationError(ParameterError):
    """Parameters, files or a bus the bridge cannot run with; ``problems`` names each."""


@dataclass(frozen=True, slots=True)
class BridgeConfiguration:
    """The bridge's validated configuration."""

    interface: str
    channel: str
    bitrate: int
    signal_map: SignalMap
    decoder: InputDecoder
    signal_timeout_s: float
    diagnostics_period_s: float


def _descriptor(spec: BridgeParameter) -> ParameterDescriptor:
    kind = {str: ParameterType.PARAMETER_STRING, int: ParameterType.PARAMETER_INTEGER,
            float: ParameterType.PARAMETER_DOUBLE}[type(spec.default)]
    result = ParameterDescriptor(name=spec.name, type=kind, description=spec.description,
                                 read_only=True)
    if spec.range is not None and isinstance(spec.default, float):
        result.floating_point_range = [FloatingPointRange(
            from_value=spec.range[0], to_value=spec.range[1], step=0.0)]
    elif spec.range is not None:
        result.integer_range = [IntegerRange(from_value=int(spec.range[0]),
                                             to_value=int(spec.range[1]), step=1)]
    return result


def _declare(node: Node) -> tuple[dict[str, Any], list[str]]:
    """Declare every bridge parameter; return the values and the problems."""
    overrides = given_parameters(node)
    values: dict[str, Any] = {}
    problems: list[str] = []
    for spec in BRIDGE_PARAMETERS:
        try:
            parameter = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except (InvalidParameterTypeException, InvalidParameterValueException) as err:
            given = overrides[spec.name].value if spec.name in overrides else None
            if isinstance(err, InvalidParameterTypeException):
                hint = (' (write it with a decimal point: ROS parameters are typed)'
                        if isinstance(spec.default, float) and isinstance(given, int) else '')
                problems.append(f'{spec.name} = {given!r}: must be of type '
                                f'{type(spec.default).__name__}{hint}')
            else:
                low, high = spec.range or (0, 0)
                problems.append(f'{spec.name} = {given!r}: must lie in [{low:g}, {high:g}]')
            parameter = node.declare_parameter(spec.name, spec.default, _descriptor(spec),
                                               ignore_override=True)
        values[spec.name] = parameter.value
    return values, problems


def _input_topics(overrides: Mapping[str, Parameter],
                  problems: list[str]) -> dict[InputName, str]:
    """Each input's topic from the ``inputs.*`` the bridge was started with (the defaults else).

    The bridge publishes the estimator's own message types, so an ``inputs.<input>.type`` of
    another type (which an estimator sharing the file would then expect) is a problem.
    """
    flat = {name: plain_value(parameter.value) for name, parameter in overrides.items()
            if name.split('.', 1)[0] == 'inputs'}
    try:
        inputs = inputs_from_flat(flat)
    except ParameterError as err:
        problems.extend(err.problems)
        return {name: name.value for name in InputName}
    for name in InputName:
        input_type = inputs.type_of(name)
        if not input_type.native:
            problems.append(
                f'inputs.{name.value}.type = {input_type.value!r}: the CAN bridge publishes '
                f'the estimator\'s own {INPUT_TOPICS[name.value]} (leave '
                f'inputs.{name.value}.type unset, or give the bridge a parameter file of its '
                'own)')
    return {name: inputs.topic(name) for name in InputName}


def _configure(values: dict[str, Any], problems: list[str]) -> BridgeConfiguration:
    """Load the DBC and the map named by the parameters; raise listing every problem."""
    for name in ('can.dbc_file', 'can.map_file'):
        if not values[name]:
            problems.append(f"{name} = '': must name a file")
    if not values['can.interface']:
        problems.append("can.interface = '': must name a python-can interface")
    signal_map: SignalMap | None = None
    decoder: InputDecoder | None = None
    if not problems:
        radius_m = float(values['vehicle.tire_radius_m'])
        radius = (TireRadius(radius_m, 'parameter vehicle.tire_radius_m') if radius_m > 0.0
                  else None)
        try:
            database = load_database(values['can.dbc_file'])
            signal_map = load_signal_map(values['can.map_file'], database,
                                         database_name=values['can.dbc_file'],
                                         vehicle_tire_radius=radius)
            decoder = InputDecoder(signal_map, database)
        except CanInputError as err:
            problems.append(str(err))
    if problems or signal_map is None or decoder is None:
        raise BridgeConfigurationError(problems)
    return BridgeConfiguration(
        interface=str(values['can.interface']), channel=str(values['can.channel']),
        bitrate=int(values['can.bitrate']), signal_map=signal_map, decoder=decoder,
        signal_timeout_s=float(values['can.signal_timeout_s']),
        diagnostics_period_s=float(values['diagnostics.period_s']))


def _open_bus(configuration: BridgeConfiguration) -> can.BusABC:
    options: dict[str, Any] = {}
    if configuration.bitrate:
        options['bitrate'] = configuration.bitrate
    try:
        return can.Bus(interface=configuration.interface, channel=configuration.channel,
                       **options)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError,
            TypeError) as err:
        raise BridgeConfigurationError([
            f'can.interface = {configuration.interface!r}, can.channel = '
            f'{configuration.channel!r}: cannot open the bus: {one_line(err)}']) from err


def _time(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // _NS_PER_S, nanosec=stamp_ns % _NS_PER_S)


class CanBridgeNode(TypedNode):
    """Publishes engine torque, gear and wheel speeds decoded from a CAN bus.

    Construction raises :class:`BridgeConfigurationError` (after destroying the node) when
    the parameters, the DBC, the map or the bus cannot be used; every problem is listed.
    """

    def __init__(self, *, node_name: str = NODE_NAME, namespace: str | None = None,
                 context: Context | None = None, cli_args: list[str] | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        """Declare the parameters, load the DBC and map, open the bus, start reading."""
        super().__init__(node_name, namespace=namespace, context=context, cli_args=cli_args,
                         parameter_overrides=parameter_overrides)
        values, problems = _declare(self)
        topics = _input_topics(given_parameters(self), problems)
        try:
            configuration = _configure(values, problems)
            bus = _open_bus(configuration)
        except BridgeConfigurationError as err:
            name = self.get_fully_qualified_name()
            self.destroy_node()
            raise BridgeConfigurationError(err.problems, source=name) from err
        self._configuration = configuration
        self._bus = bus
        self._decoder = configuration.decoder
        self._frame_id = configuration.signal_map.frame_id
        self._lock = threading.Lock()
        self._bus_errors = 0
        self._last_bus_error = ''
        self._callback_errors = 0
        self._published: Counter[InputName] = Counter()
        self._diagnostics = BridgeDiagnostics(
            name=f'{self.get_fully_qualified_name()}: CAN inputs',
            hardware_id=f'{configuration.interface}:{configuration.channel}',
            signals=configuration.signal_map.signal_labels,
            signal_timeout_s=configuration.signal_timeout_s,
            period_start_ns=self._now_ns())
        # Where an estimator reading the same parameter file subscribes (inputs.<input>.topic).
        self._torque_pub = self.create_publisher(
            EngineTorque, topics[InputName.ENGINE_TORQUE], PUBLISH_QOS)
        self._gear_pub = self.create_publisher(GearState, topics[InputName.GEAR], PUBLISH_QOS)
        self._speeds_pub = self.create_publisher(
            WheelSpeeds, topics[InputName.WHEEL_SPEEDS], PUBLISH_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                      DIAGNOSTICS_QOS)
        self._timer = self.create_timer(configuration.diagnostics_period_s, self._report)
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read_bus, name='can-bridge-reader',
                                        daemon=True)
        self._reader.start()
        self.get_logger().info(
            f'reading {configuration.interface} bus {configuration.channel!r} with '
            f'{values["can.dbc_file"]} and {configuration.signal_map.path}')

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _read_bus(self) -> None:
        """The reader thread: receive, decode and publish until asked to stop."""
        while not self._stop.is_set():
            try:
                frame = self._bus.recv(timeout=RECEIVE_TIMEOUT_S)
            except Exception as err:  # noqa: BLE001 -- a bus error must not end the thread
                with self._lock:
                    self._bus_errors += 1
                    self._last_bus_error = one_line(err) or type(err).__name__
                self._log_error(f'reading the CAN bus failed (counted in /diagnostics): '
                                f'{self._last_bus_error}')
                self._stop.wait(BUS_ERROR_PAUSE_S)
                continue
            if frame is None:
                continue
            try:
                self._handle(frame)
            except Exception:  # noqa: BLE001 -- nothing may escape the reader thread
                with self._lock:
                    self._callback_errors += 1
                self._log_error(f'handling a CAN frame failed (counted in /diagnostics):\n'
                                f'{traceback.format_exc()}')

    def _log_error(self, text: str) -> None:
        if not self._stop.is_set():
            self.get_logger().error(text, throttle_duration_sec=ERROR_LOG_THROTTLE_S)

    def _handle(self, frame: can.Message) -> None:
        stamp_ns = self._now_ns()
        with self._lock:
            samples = self._decoder.feed(
                arbitration_id=frame.arbitration_id, is_extended=frame.is_extended_id,
                data=bytes(frame.data), stamp_ns=stamp_ns, is_remote=frame.is_remote_frame,
                is_error=frame.is_error_frame)
        for sample in samples:
            self._publish(sample)

    def _publish(self, sample: InputSample) -> None:
        header = Header(stamp=_time(sample.stamp_ns), frame_id=self._frame_id)
        if isinstance(sample, TorqueSample):
            self._torque_pub.publish(EngineTorque(header=header, torque_nm=sample.torque_nm))
            name = InputName.ENGINE_TORQUE
        elif isinstance(sample, GearSample):
            self._gear_pub.publish(GearState(header=header, gear=sample.gear))
            name = InputName.GEAR
        elif isinstance(sample, WheelSpeedSample):
            front_left, front_right, rear_left, rear_right = sample.wheel_speeds_radps
            self._speeds_pub.publish(WheelSpeeds(
                header=header, front_left=front_left, front_right=front_right,
                rear_left=rear_left, rear_right=rear_right))
            name = InputName.WHEEL_SPEEDS
        with self._lock:
            self._published[name] += 1

    def _report(self) -> None:
        try:
            now_ns = self._now_ns()
            with self._lock:
                snapshot = BridgeSnapshot(
                    counts=copy.deepcopy(self._decoder.counts),
                    last_value_ns=dict(self._decoder.last_value_ns),
                    bus_errors=self._bus_errors, last_bus_error=self._last_bus_error,
                    callback_errors=self._callback_errors,
                    published={name: self._published[name] for name in InputName})
            status = self._diagnostics.report(snapshot, now_ns)
            header = Header(stamp=_time(now_ns))
            self._diagnostics_pub.publish(DiagnosticArray(header=header, status=[status]))
        except Exception:  # noqa: BLE001 -- a timer callback must never take the node down
            with self._lock:
                self._callback_errors += 1
            self._log_error(f'diagnostics report failed:\n{traceback.format_exc()}')

    def stop_reading(self, timeout_s: float = 2.0) -> None:
        """Stop the reader thread and close the bus; later calls do nothing."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._reader.join(timeout=timeout_s)
        try:
            self._bus.shutdown()
        except Exception as err:  # noqa: BLE001 -- closing must not fail the shutdown
            self.get_logger().warning(f'closing the CAN bus: {one_line(err)}')

    def destroy_node(self) -> None:
        """Stop reading the bus, then destroy the node."""
        if hasattr(self, '_stop'):
            self.stop_reading()
        super().destroy_node()


def _usage_epilog() -> str:
    kinds = {str: 'string', int: 'integer', float: 'double'}
    lines = [f'  {spec.name} ({kinds[type(spec.default)]}, default {spec.default!r}): '
             f'{spec.description}' for spec in BRIDGE_PARAMETERS]
    return '\n'.join([
        f'Node name: {NODE_NAME}. Topics (relative: a namespace or remap moves them):',
        '  out engine_torque   tract_estimator_msgs/EngineTorque  sensor data (best effort)',
        '  out gear            tract_estimator_msgs/GearState     sensor data',
        '  out wheel_speeds    tract_estimator_msgs/WheelSpeeds   sensor data',
        '  out /diagnostics    diagnostic_msgs/DiagnosticArray    reliable, keep last 10',
        'Each message is stamped with the node clock when its frame was received.',
        'inputs.<input>.topic (engine_torque, gear, wheel_speeds) of a parameter file shared',
        'with the estimator moves each input topic where the estimator subscribes.',
        '',
        'Parameters (with --ros-args --params-file FILE, or -p name:=value):',
        *lines,
        '  inputs.<input>.topic (string, default the input name): where to publish it',
        '',
        'Example:',
        '  tract_can_bridge --ros-args --params-file config/gillespie_rwd.yaml \\',
        '      -p can.channel:=can0 -p can.dbc_file:=car.dbc -p can.map_file:=car_map.yaml',
    ])


def main(argv: Sequence[str] | None = None) -> int:
    """Run the bridge until SIGINT, SIGTERM or shutdown; return the exit code.

    ``argv`` is the full command line, program name first (``sys.argv`` when None). Exit codes:
    0 after a clean stop or ``--help``, 1 for unusable parameters, files or bus, 2 for invalid
    arguments.
    """
    arguments = list(sys.argv if argv is None else argv)
    prog = os.path.basename(arguments[0]) if arguments else ''
    if not prog or prog.endswith('.py'):  # python -m tract_estimator.ros.can_bridge
        prog = NODE_NAME
    return run_until_stopped(prog, lambda: _run(prog, arguments))


def _run(prog: str, arguments: list[str]) -> int:
    try:
        non_ros = remove_ros_args(arguments)
        argparse.ArgumentParser(
            prog=prog, formatter_class=argparse.RawDescriptionHelpFormatter,
            description='Publish the estimator\'s inputs (engine torque, gear, wheel speeds) '
                        'decoded from a CAN bus with a DBC and a signal map. Arguments after '
                        '--ros-args go to ROS.',
            epilog=_usage_epilog()).parse_args(non_ros[1:])
        rclpy.init(args=arguments)
    except SystemExit as done:  # --help, or an argparse error already printed
        return done.code if isinstance(done.code, int) else 2
    except Exception as err:  # noqa: BLE001 -- rcl's errors: bad --ros-args or params file
        print(f'{prog}: {err}', file=sys.stderr)
        return 2
    return run_node(CanBridgeNode, logger_name=NODE_NAME, refusals=(BridgeConfigurationError,),
                    before_destroy=CanBridgeNode.stop_reading)


if __name__ == '__main__':
    sys.exit(main())
