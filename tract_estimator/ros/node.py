"""The ``tract_estimator`` node: live per-wheel loads, traction margin and torque cap.

It converts each input message to a sample, hands it to
:class:`tract_estimator.runtime.Estimator`, and publishes one message on every output topic of
:data:`tract_estimator.messages.outputs.OUTPUTS` (the torque cap first) per ``wheel_speeds``
message, stamped with that message's stamp. The physics and the input checks are the
estimator's; this module only does ROS plumbing. Topics, types and QoS are those of
``docs/interfaces.md``; ``docs/node.md`` describes them with the parameters.

Each input is subscribed on ``inputs.<input>.topic`` with ``inputs.<input>.type``: the
estimator's own messages by default, taken as serialized CDR (``raw=True``) and read by the
package's own codecs (:data:`tract_estimator.ros.conversions.RAW_INPUTS`), or a standard type
(``sensor_msgs/msg/JointState``, ``std_msgs/msg/Float64``, ...) converted by the adapters of
:mod:`tract_estimator.runtime.adapters`; those without a header are stamped with the node clock
at receipt (``docs/inputs.md``). The outputs go out as CDR bytes too
(:class:`~tract_estimator.messages.outputs.OutputEncoder`): the bytes rclpy's messages would
give, without building four Python messages per input.

Run it as ``tract_estimator_node``, ``tract node`` or ``python -m tract_estimator.ros.node``,
each followed by ``--ros-args ...``. It starts only with a complete vehicle: every required
vehicle and drivetrain parameter set (by ``--params-file`` or ``-p``), or
``-p use_example_vehicle:=true`` for the built-in example car; it then logs one line naming the
vehicle and where its parameters came from.
"""

from __future__ import annotations

if __name__ == '__main__':  # python -m tract_estimator.ros.node: stop signals before imports
    from tract_estimator.ros import stop_signals as _early_stop_signals

    _early_stop_signals.install('tract_estimator_node', 0)

import argparse
import os
import re
import sys
import textwrap
import threading
import traceback
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ROSClock
from rclpy.clock_type import ClockType
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Header

from tract_estimator.config.inputs import InputsConfig
from tract_estimator.config.parameter_schema import PHYSICS_PARAMETERS
from tract_estimator.core.friction import FrictionMode
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import Layout, TractionParams
from tract_estimator.messages.outputs import OUTPUTS, OutputEncoder
from tract_estimator.ros.conversions import (
    OUTPUT_MESSAGE_TYPES,
    RAW_INPUTS,
    InputDecodeError,
    message_class,
)
from tract_estimator.ros.diagnostics import TractionDiagnostics
from tract_estimator.ros.executors import EXECUTOR_KINDS, run_node, run_until_stopped
from tract_estimator.ros.node_base import TypedNode
from tract_estimator.ros.parameters import (
    EXAMPLE_VEHICLE_HINT,
    NODE_PARAMETERS,
    USE_EXAMPLE_VEHICLE,
    ConfigurationError,
    NodeConfiguration,
    configuration_from_flat,
    current_parameters,
    declare_node_parameters,
    given_parameters,
    plain_value,
    usage_lines,
)
from tract_estimator.ros.qos import DIAGNOSTICS_QOS, INPUT_QOS, OUTPUT_QOS
from tract_estimator.ros.raw_path import RawInputPath, ReceiptClock
from tract_estimator.ros.topic_watch import TopicWatch
from tract_estimator.runtime import (
    Estimator,
    InputName,
)

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.parameter import Parameter

NODE_NAME = 'tract_estimator'

ERROR_LOG_THROTTLE_S = 5.0
"""Least time between two logs of caught callback exceptions [s]; all are counted."""

NAME_CHECK_PERIOD_S = 0.5
"""How often the node looks for another node of its name on the graph at start-up [s]."""

NAME_CHECKS = 20
"""How many times it looks (discovery takes a moment, seconds on a loaded machine), then stops
looking: 10 s in all, at a cost of one graph query each."""

_PARAMETER_NAMES = frozenset(spec.name for spec in NODE_PARAMETERS)


def _adapted_types(inputs: InputsConfig, problems: list[str]) -> dict[InputName, type[Any]]:
    """The rclpy class of each input in a standard type; a problem for one not installed."""
    found: dict[InputName, type[Any]] = {}
    for name in InputName:
        input_type = inputs.type_of(name)
        if not input_type.native:
            try:
                found[name] = message_class(input_type.value)
            except ValueError as err:
                problems.append(f'inputs.{name}.type = {input_type.value!r}: {err}')
    return found


class TractEstimatorNode(TypedNode):
    """Per-wheel loads, traction margin and torque cap from engine torque, gear and wheel speeds.

    Construction raises :class:`ConfigurationError` (after destroying the node) when the
    parameters it was given cannot describe a vehicle; every problem is listed.

    None of its endpoints has rclpy's default QoS-event handlers, waitables the executor goes
    through at every wake-up: the node looks at the graph at each report instead
    (:mod:`tract_estimator.ros.topic_watch`), logs an endpoint of another node that cannot
    match one of its own, and lists it in /diagnostics.
    """

    QOS_EVENT_HANDLERS = False

    def __init__(self, *, node_name: str = NODE_NAME, namespace: str | None = None,
                 context: Context | None = None, cli_args: list[str] | None = None,
                 parameter_overrides: list[Parameter] | None = None,
                 parameter_source: str = 'parameter overrides') -> None:
        """Declare the parameters, validate them, and create the topics and the timers.

        ``parameter_source`` says where the parameters came from, for the start-up line (the
        node's main names the parameter files and counts the ``-p`` overrides).
        """
        super().__init__(node_name, namespace=namespace, context=context, cli_args=cli_args,
                         parameter_overrides=parameter_overrides)
        problems = declare_node_parameters(self)
        configuration: NodeConfiguration | None = None
        try:
            configuration = _checked_configuration(current_parameters(self))
        except ConfigurationError as err:
            problems.extend(problem for problem in err.problems if problem not in problems)
        adapted_types: dict[InputName, type[Any]] = {}
        if configuration is not None:
            adapted_types = _adapted_types(configuration.inputs, problems)
        if problems or configuration is None:
            name = self.get_fully_qualified_name()
            self.destroy_node()
            raise ConfigurationError(problems, source=name)
        self._lock = threading.Lock()
        self._estimator = Estimator(configuration.params, configuration.settings)
        self._configuration = configuration
        # Receipt times stamp the zero-stamped inputs; a node clock that goes back (a /clock
        # reset, a bag played with --loop) is noticed here and restarts the diagnostics.
        self._receipt_clock = ReceiptClock(self.get_clock().handle, self._estimator,
                                           self._on_clock_back, sim_time=self._sim_time())
        self._diagnostics = TractionDiagnostics(
            name=f'{self.get_fully_qualified_name()}: traction',
            hardware_id=configuration.hardware_id or self.get_fully_qualified_name(),
            period_start_ns=self._now_ns())

        # In OUTPUTS order: the cap first, it is what a torque controller waits for. They
        # are published as CDR bytes: the bytes rclpy's messages would give. Stamps
        # unchecked: an input stamped before 1970 gets outputs stamped so, as rclpy's did.
        output_publishers = [
            self.create_publisher(OUTPUT_MESSAGE_TYPES[output.type_name], output.topic,
                                  OUTPUT_QOS).publish
            for output in OUTPUTS]
        # The per-message work of the inputs in our own types, and the publishing of every
        # output set, in one compiled call (ros/raw_path.py).
        activity = self._diagnostics.activity
        self._raw_path = RawInputPath(
            estimator=self._estimator, lock=self._lock, clock=self._receipt_clock,
            codecs=(RAW_INPUTS[InputName.ENGINE_TORQUE].codec, RAW_INPUTS[InputName.GEAR].codec,
                    RAW_INPUTS[InputName.WHEEL_SPEEDS].codec),
            fallbacks=(RAW_INPUTS[InputName.ENGINE_TORQUE].deserialized,
                       RAW_INPUTS[InputName.GEAR].deserialized,
                       RAW_INPUTS[InputName.WHEEL_SPEEDS].deserialized),
            activity=(activity[InputName.ENGINE_TORQUE], activity[InputName.GEAR],
                      activity[InputName.WHEEL_SPEEDS]),
            outputs=self._diagnostics.outputs,
            encoder=OutputEncoder(OUTPUTS, check_stamps=False),
            publishers=output_publishers, on_error=self._on_callback_error)
        native_callbacks = {InputName.ENGINE_TORQUE: self._raw_path.on_engine_torque,
                            InputName.GEAR: self._raw_path.on_gear,
                            InputName.WHEEL_SPEEDS: self._raw_path.on_wheel_speeds}
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                      DIAGNOSTICS_QOS)
        # The standard qos_overrides.<topic>.subscription.{depth,history,reliability}
        # parameters let a deployment deepen the input queues without a code change.
        overrides = QoSOverridingOptions.with_default_policies()
        inputs = configuration.inputs
        for input_name in InputName:
            topic, input_type = inputs.topic(input_name), inputs.type_of(input_name)
            # The estimator's own types as CDR bytes (raw): no rclpy message per input.
            raw = input_type.native
            callback: Callable[[Any], None]
            if raw:  # the compiled path catches, counts and logs (on_callback_error)
                message_type = RAW_INPUTS[input_name].message_type
                callback = native_callbacks[input_name]
            else:
                message_type = adapted_types[input_name]
                callback = self._guarded(input_name.value, self._adapted(input_name))
            self.create_subscription(message_type, topic, callback, INPUT_QOS,
                                     qos_overriding_options=overrides, raw=raw)
        self._diagnostics_timer = self.create_timer(
            configuration.diagnostics_period_s, self._guarded('diagnostics', self._report))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._topic_watch = TopicWatch(self)
        self._name_checks_left = NAME_CHECKS
        self._name_timer = self.create_timer(
            NAME_CHECK_PERIOD_S, self._guarded('name check', self._check_same_name),
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(startup_line(
            self.get_fully_qualified_name(), configuration.params, parameter_source,
            friction_mode=configuration.settings.friction.mode,
            example_keys=self._example_keys()))

    @property
    def estimator(self) -> Estimator:
        """The estimator the node feeds (for inspection; do not feed it from outside)."""
        return self._estimator

    @property
    def inputs(self) -> InputsConfig:
        """Where the inputs come from and how they are converted, as now configured."""
        return self._configuration.inputs

    def _now_ns(self) -> int:
        return self._receipt_clock.now_ns()

    def _sim_time(self) -> bool:
        """Whether the node clock is on sim time (rclpy's TimeSource, after use_sim_time)."""
        clock = self.get_clock()
        return isinstance(clock, ROSClock) and clock.ros_time_is_active

    def _example_keys(self) -> list[str]:
        """The vehicle, drivetrain and road keys taken from the example car."""
        if self.get_parameter(USE_EXAMPLE_VEHICLE.name).value is not True:
            return []
        given = given_parameters(self)
        return [spec.name for spec in PHYSICS_PARAMETERS if spec.name not in given]

    def same_name_count(self) -> int:
        """How many nodes on the graph have this node's fully-qualified name, itself included."""
        own = (self.get_name(), self.get_namespace())
        return sum(1 for entry in self.get_node_names_and_namespaces() if entry == own)

    def _check_same_name(self) -> None:
        self._name_checks_left -= 1
        count = self.same_name_count()
        if count > 1:
            name = self.get_fully_qualified_name()
            self.get_logger().warning(
                f'another node named {name} is on the ROS graph ({count} in all): each would '
                'publish its own outputs and /diagnostics on the same topics; rename this one '
                'with --ros-args -r __node:=NEW_NAME or move it with -r __ns:=/NAMESPACE')
        if count > 1 or self._name_checks_left <= 0:
            # Destroyed, not only cancelled: a cancelled timer stays in every wait set.
            self.destroy_timer(self._name_timer)

    def _on_clock_back(self, back_ns: int, now_ns: int) -> None:
        """The node clock went back ``back_ns`` [ns] to ``now_ns`` [ns] between two receipts."""
        back_s = back_ns * 1e-9
        self._diagnostics.on_clock_jump(back_s, now_ns)
        self.get_logger().warning(
            f'the node clock went back {back_s:.3f} s (a /clock reset, a bag played with '
            '--loop): ages and rates restart; zero-stamped inputs are stamped on the new '
            'time', throttle_duration_sec=ERROR_LOG_THROTTLE_S)

    def _on_callback_error(self, what: str, err: Exception) -> None:
        """Count and log an exception a callback caught (it never reaches the executor)."""
        self._diagnostics.on_callback_error()
        if isinstance(err, InputDecodeError):  # bad bytes from a publisher: no traceback
            self.get_logger().error(f'{err}; counted in /diagnostics',
                                    throttle_duration_sec=ERROR_LOG_THROTTLE_S)
            return
        trace = ''.join(traceback.format_exception(err))
        self.get_logger().error(
            f'{what} callback failed; counted in /diagnostics, the node continues:\n{trace}',
            throttle_duration_sec=ERROR_LOG_THROTTLE_S)

    def _guarded(self, what: str, callback: Callable[..., None]) -> Callable[..., None]:
        """``callback`` wrapped so that an exception is counted and logged, never raised."""
        def run(*arguments: object) -> None:
            try:
                callback(*arguments)
            except Exception as err:  # noqa: BLE001 -- a callback must never take the node down
                self._on_callback_error(what, err)
        return run

    def _adapted(self, name: InputName) -> Callable[[Any], None]:
        """The callback of an input in a standard type: adapt, then feed the estimator."""
        def on_message(msg: Any) -> None:
            now_ns = self._receipt_clock.receipt_ns()
            self._diagnostics.on_input(name, now_ns)
            with self._lock:
                output = self._estimator.on_input(
                    self._configuration.inputs.adapters.adapt(name, msg, now_ns))
            if output is not None:  # wheel speeds: JointState has a header
                self._raw_path.publish(output, str(msg.header.frame_id))
        return on_message

    def _report(self) -> None:
        # Once per report, in case the clock was switched other than by a parameter update
        # this node saw (the receipt clock reads the system time directly unless on sim time).
        self._receipt_clock.follow(self._sim_time())
        incompatible = self._watch_topics()
        now_ns = self._now_ns()
        with self._lock:
            status = self._diagnostics.report(self._estimator.stats, now_ns,
                                              stamp_clock=self._estimator.clock,
                                              incompatible=incompatible)
        header = Header(stamp=self.get_clock().now().to_msg())
        self._diagnostics_pub.publish(DiagnosticArray(header=header, status=[status]))

    def _watch_topics(self) -> list[str] | None:
        """Look at the graph (log what is new); the mismatches now, None if the look failed.

        A failed look (an rmw without graph counts, a context shutting down) is logged and
        reported as such; the report goes out all the same.
        """
        try:
            for mismatch in self._topic_watch.check():
                self.get_logger().warning(mismatch.log_line())
        except Exception as err:  # noqa: BLE001 -- the report must go out without it
            self.get_logger().warning(
                f'could not look for incompatible endpoints on the node\'s topics: {err!r}',
                throttle_duration_sec=ERROR_LOG_THROTTLE_S)
            return None
        return [mismatch.text() for mismatch in self._topic_watch.current]

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Accept an update only if the whole resulting configuration is valid."""
        try:
            flat = current_parameters(self)
            flat.update({item.name: plain_value(item.value) for item in parameters
                         if item.name in _PARAMETER_NAMES})
            _checked_configuration(flat)
        except ConfigurationError as err:
            return SetParametersResult(successful=False, reason='; '.join(err.problems))
        except Exception as err:  # noqa: BLE001 -- refuse the update rather than raise
            return SetParametersResult(successful=False, reason=f'cannot validate: {err!r}')
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        """Put an accepted update in force; whatever goes wrong, the node keeps running.

        rclpy raises what a post-set callback raises out of ``set_parameters``, which ends the
        node when it serves the SetParameters service: here an exception leaves the previous
        configuration in force, is counted in /diagnostics and logged.
        """
        if any(item.name == 'use_sim_time' for item in parameters):
            self._receipt_clock.follow(self._sim_time())  # the TimeSource switched the clock
        changed = sorted(item.name for item in parameters if item.name in _PARAMETER_NAMES)
        if not changed:
            return
        try:
            self._reconfigure(changed)
        except Exception:  # noqa: BLE001 -- a parameter update must never take the node down
            self._diagnostics.on_callback_error()
            self.get_logger().error(
                f'parameter update of {", ".join(changed)} not applied: the previous '
                'configuration stays in force (the parameters now read the new values; set '
                f'them again); counted in /diagnostics:\n{traceback.format_exc()}')

    def _reconfigure(self, changed: list[str]) -> None:
        """Build the new configuration, then swap it in: the estimator, the diagnostics."""
        configuration = _checked_configuration(current_parameters(self))
        previous = self._configuration
        with self._lock:
            self._estimator.reconfigure(configuration.params, configuration.settings)
            self._diagnostics.hardware_id = (configuration.hardware_id
                                             or self.get_fully_qualified_name())
            # Units, tables, signs and the tire radius of the adapters may change; topics and
            # types are read-only (the subscriptions stay).
            self._configuration = configuration
        if configuration.diagnostics_period_s != previous.diagnostics_period_s:
            self.destroy_timer(self._diagnostics_timer)
            self._diagnostics_timer = self.create_timer(
                configuration.diagnostics_period_s, self._guarded('diagnostics', self._report))
        self.get_logger().info(f'parameters updated: {", ".join(changed)}')


def _checked_configuration(flat: dict[str, object]) -> NodeConfiguration:
    """The validated configuration, with its vehicle model built once to be sure it can be.

    Raises ConfigurationError listing the problems, or naming the exception of a model that
    cannot be built (the ranges should make that impossible: this is the last line).
    """
    configuration = configuration_from_flat(flat)
    try:
        VehicleModel.from_params(configuration.params)
    except Exception as err:  # refuse the parameters rather than fail in a callback later
        raise ConfigurationError([f'cannot build the vehicle model: {err!r}']) from err
    return configuration


def _axle_text(params: TractionParams, axle: str) -> str:
    drivetrain = params.drivetrain
    construction = getattr(drivetrain, f'{axle}_axle').value
    differential = getattr(drivetrain, f'{axle}_differential').value.replace('_', '-')
    return f'{axle} {construction} axle, {differential} differential'


def startup_line(node_name: str, params: TractionParams, source: str, *,
                 friction_mode: FrictionMode = FrictionMode.ONLINE,
                 example_keys: Sequence[str] = ()) -> str:
    """The one line the node logs at start: vehicle, layout, friction and parameter source."""
    vehicle, drivetrain = params.vehicle, params.drivetrain
    layout = drivetrain.layout
    if layout is Layout.AWD:
        axles = (f'{_axle_text(params, "front")} and {_axle_text(params, "rear")}, '
                 f'{drivetrain.front_torque_fraction:g} of the drive in front')
    else:
        axles = _axle_text(params, 'rear' if layout is Layout.RWD else 'front')
    example = (f'; the built-in example car ({USE_EXAMPLE_VEHICLE.name}) for '
               f'{len(example_keys)} keys not given' if example_keys else '')
    mu = params.road.friction_coefficient
    friction = (f'friction estimated online from prior mu {mu:g} (estimator.friction.mode '
                'online)' if friction_mode is FrictionMode.ONLINE else
                f'friction fixed at mu {mu:g} (estimator.friction.mode fixed)')
    return (f'{node_name}: vehicle {vehicle.mass_kg:g} kg, {layout.value} ({axles}), '
            f'{drivetrain.gear_count} gears, tire radius {vehicle.tire_radius_m:g} m; '
            f'{friction}; parameters from {source}{example}')


def parameter_source(arguments: Sequence[str]) -> str:
    """Where the ROS arguments take the parameters from: files and ``-p`` overrides."""
    files = [arguments[index + 1] for index, item in enumerate(arguments[:-1])
             if item == '--params-file']
    overrides = sum(1 for item in arguments if item in ('-p', '--param'))
    parts = [f'{", ".join(files)}'] if files else ['no parameter file']
    if overrides:
        parts.append(f'{overrides} -p override{"s" if overrides != 1 else ""}')
    return ' and '.join(parts)


EXECUTORS = EXECUTOR_KINDS
"""Executors ``--executor`` offers; ``single`` is the default. rclpy 7.1's experimental
EventsExecutor is left out: across processes it neither delivered outputs nor stopped on SIGINT
within 20 s here (and it busy-waits and ignores sim time)."""


def _usage_epilog() -> str:
    return '\n'.join([
        f'Node name: {NODE_NAME}. Topics (relative: a namespace or remap moves them):',
        '  in  engine_torque   tract_estimator_msgs/EngineTorque  sensor data (best effort)',
        '  in  gear            tract_estimator_msgs/GearState     sensor data',
        '  in  wheel_speeds    tract_estimator_msgs/WheelSpeeds   sensor data',
        '      (inputs.<input>.topic and .type choose another topic and a standard type:',
        '      sensor_msgs/msg/JointState, std_msgs/msg/Float64, Int8, ...; docs/inputs.md)',
        '  out wheel_loads     tract_estimator_msgs/WheelLoads    reliable, keep last 1',
        '  out traction_state  tract_estimator_msgs/TractionState reliable, keep last 1',
        '  out torque_cap      tract_estimator_msgs/TorqueCap     reliable, keep last 1',
        '  out friction_estimate tract_estimator_msgs/FrictionEstimate reliable, keep last 1',
        '  out /diagnostics    diagnostic_msgs/DiagnosticArray    reliable, keep last 10',
        'One set of outputs per wheel_speeds message, stamped with its header stamp.',
        '',
        'Parameters (set them with --ros-args --params-file FILE, or -p name:=value):',
        *usage_lines(),
        '',
        'Examples:',
        '  tract_estimator_node --ros-args --params-file config/gillespie_rwd.yaml',
        '  tract node --ros-args --params-file car1.yaml -r __ns:=/car1 -r wheel_speeds:=ws_in '
        '-p use_sim_time:=true',
        '  tract node --ros-args -p use_example_vehicle:=true     # the example car, to try it',
    ])


def _parse_options(prog: str, arguments: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog=prog, formatter_class=argparse.RawDescriptionHelpFormatter,
        usage=f'{prog} [-h] [--executor {{{",".join(EXECUTORS)}}}] '
              '[--ros-args ROS_ARGUMENTS ...]',
        description=textwrap.fill(
            'Live traction estimation: per-wheel loads, traction margin and torque cap from '
            'engine torque, gear and wheel speeds. ROS arguments (parameter file, -p '
            'name:=value, remaps, namespace) go after --ros-args; the vehicle and drivetrain '
            'parameters are required (or -p use_example_vehicle:=true).', 79),
        epilog=_usage_epilog())
    parser.add_argument('--executor', choices=EXECUTORS, default='single',
                        help='executor that spins the node (default: single; multi runs '
                             'the callbacks on a thread pool, one at a time)')
    return parser.parse_args(list(arguments))


_RCL_SOURCE_LOCATION = re.compile(r',? at /\S+:\d+')


def _rcl_message(err: Exception) -> str:
    """The error of rcl on one line, without its source locations (``at /src/parse.c:258``)."""
    return ' '.join(_RCL_SOURCE_LOCATION.sub('', str(err)).split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT, SIGTERM or shutdown; return the exit code.

    ``argv`` is the full command line, program name first (``sys.argv`` when None). Exit codes:
    0 after a clean shutdown, a stop signal (also one during start-up) or ``--help``; 1 for
    invalid or missing parameters; 2 for invalid arguments or a parameter file rcl refuses.
    """
    arguments = list(sys.argv if argv is None else argv)
    prog = os.path.basename(arguments[0]) if arguments else ''
    if not prog or prog.endswith('.py'):  # python -m tract_estimator.ros.node
        prog = 'tract_estimator_node'
    return run_until_stopped(prog, lambda: _run(prog, arguments))


def _run(prog: str, arguments: list[str]) -> int:
    try:
        non_ros = remove_ros_args(arguments)
        options = _parse_options(prog, non_ros[1:])
        rclpy.init(args=arguments)
    except SystemExit as done:  # --help, or an argparse error already printed
        return done.code if isinstance(done.code, int) else 2
    except Exception as err:  # noqa: BLE001 -- rcl's errors: bad --ros-args or params file
        print(f'{prog}: {_rcl_message(err)}', file=sys.stderr)
        return 2
    return run_node(lambda: TractEstimatorNode(parameter_source=parameter_source(arguments)),
                    logger_name=NODE_NAME, refusals=(ConfigurationError,),
                    describe=_refusal_text, executor_kind=options.executor)


def _refusal_text(err: Exception) -> str:
    """The start-up refusal as logged: with the way to the example car when keys are missing."""
    problems = err.problems if isinstance(err, ConfigurationError) else []
    hint = (f'\n  ({EXAMPLE_VEHICLE_HINT})'
            if any(problem.split(': ', 1)[-1].startswith('missing (') for problem in problems)
            else '')
    return f'{err}{hint}'


if __name__ == '__main__':
    sys.exit(main())
