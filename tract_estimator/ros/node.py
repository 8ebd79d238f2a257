"""The ``tract_estimator`` node: live per-wheel loads, traction margin and torque cap.

It converts each input message to a sample, hands it to
:class:`tract_estimator.runtime.Estimator`, and publishes one WheelLoads, TractionState and
TorqueCap per ``wheel_speeds`` message, stamped with that message's stamp. The physics and the
input checks are the estimator's; this module only does ROS plumbing. Topics, types and QoS
are those of ``docs/interfaces.md``; ``docs/node.md`` describes them with the parameters.

Run it as ``tract_estimator_node``, ``tract node`` or ``python -m tract_estimator.ros.node``,
each followed by ``--ros-args ...``.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.utilities import ok, remove_ros_args, try_shutdown
from std_msgs.msg import Header
from tract_estimator_msgs.msg import EngineTorque, GearState, WheelSpeeds

from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.ros.conversions import (
    OUTPUT_MESSAGE_TYPES,
    gear_sample,
    output_messages,
    torque_sample,
    wheel_speed_sample,
)
from tract_estimator.ros.diagnostics import TractionDiagnostics
from tract_estimator.ros.node_base import TypedNode
from tract_estimator.ros.parameters import (
    NODE_PARAMETERS,
    ConfigurationError,
    NodeConfiguration,
    configuration_from_flat,
    current_parameters,
    declare_node_parameters,
    plain_value,
    usage_lines,
)
from tract_estimator.ros.qos import DIAGNOSTICS_QOS, INPUT_QOS, OUTPUT_QOS
from tract_estimator.runtime import Estimator, InputName

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.parameter import Parameter

NODE_NAME = 'tract_estimator'

ERROR_LOG_THROTTLE_S = 5.0
"""Least time between two logs of caught callback exceptions [s]; all are counted."""

_PARAMETER_NAMES = frozenset(spec.name for spec in NODE_PARAMETERS)


class TractEstimatorNode(TypedNode):
    """Per-wheel loads, traction margin and torque cap from engine torque, gear and wheel speeds.

    Construction raises :class:`ConfigurationError` (after destroying the node) when the
    parameters it was given cannot describe a vehicle; every problem is listed.
    """

    def __init__(self, *, node_name: str = NODE_NAME, namespace: str | None = None,
                 context: Context | None = None, cli_args: list[str] | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        """Declare the parameters, validate them, and create the topics and the timer."""
        super().__init__(node_name, namespace=namespace, context=context, cli_args=cli_args,
                         parameter_overrides=parameter_overrides)
        problems = declare_node_parameters(self)
        configuration: NodeConfiguration | None = None
        try:
            configuration = configuration_from_flat(current_parameters(self))
        except ConfigurationError as err:
            problems.extend(err.problems)
        if problems or configuration is None:
            name = self.get_fully_qualified_name()
            self.destroy_node()
            raise ConfigurationError(problems, source=name)
        self._lock = threading.Lock()
        self._estimator = Estimator(configuration.params, configuration.settings)
        self._configuration = configuration
        self._diagnostics = TractionDiagnostics(
            name=f'{self.get_fully_qualified_name()}: traction',
            hardware_id=configuration.hardware_id or self.get_fully_qualified_name(),
            period_start_ns=self._now_ns())

        self._output_pubs = {
            output.topic: self.create_publisher(OUTPUT_MESSAGE_TYPES[output.type_name],
                                                output.topic, OUTPUT_QOS)
            for output in OUTPUTS}
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                      DIAGNOSTICS_QOS)
        # The standard qos_overrides.<topic>.subscription.{depth,history,reliability}
        # parameters let a deployment deepen the input queues without a code change.
        overrides = QoSOverridingOptions.with_default_policies()
        self.create_subscription(EngineTorque, 'engine_torque',
                                 self._guarded('engine_torque', self._on_engine_torque),
                                 INPUT_QOS, qos_overriding_options=overrides)
        self.create_subscription(GearState, 'gear', self._guarded('gear', self._on_gear),
                                 INPUT_QOS, qos_overriding_options=overrides)
        self.create_subscription(WheelSpeeds, 'wheel_speeds',
                                 self._guarded('wheel_speeds', self._on_wheel_speeds),
                                 INPUT_QOS, qos_overriding_options=overrides)
        self._diagnostics_timer = self.create_timer(
            configuration.diagnostics_period_s, self._guarded('diagnostics', self._report))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

    @property
    def estimator(self) -> Estimator:
        """The estimator the node feeds (for inspection; do not feed it from outside)."""
        return self._estimator

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _guarded(self, what: str, callback: Callable[..., None]) -> Callable[..., None]:
        """``callback`` wrapped so that an exception is counted and logged, never raised."""
        def run(*arguments: object) -> None:
            try:
                callback(*arguments)
            except Exception:  # noqa: BLE001 -- a callback must never take the node down
                self._diagnostics.on_callback_error()
                self.get_logger().error(
                    f'{what} callback failed; counted in /diagnostics, the node continues:\n'
                    f'{traceback.format_exc()}', throttle_duration_sec=ERROR_LOG_THROTTLE_S)
        return run

    def _on_engine_torque(self, msg: EngineTorque) -> None:
        now_ns = self._now_ns()
        self._diagnostics.on_input(InputName.ENGINE_TORQUE, now_ns)
        with self._lock:
            self._estimator.on_engine_torque(torque_sample(msg, now_ns))

    def _on_gear(self, msg: GearState) -> None:
        now_ns = self._now_ns()
        self._diagnostics.on_input(InputName.GEAR, now_ns)
        with self._lock:
            self._estimator.on_gear(gear_sample(msg, now_ns))

    def _on_wheel_speeds(self, msg: WheelSpeeds) -> None:
        now_ns = self._now_ns()
        self._diagnostics.on_input(InputName.WHEEL_SPEEDS, now_ns)
        with self._lock:
            output = self._estimator.on_wheel_speeds(wheel_speed_sample(msg, now_ns))
        # In OUTPUTS order: the cap first, it is what a torque controller waits for.
        for topic, message in output_messages(output.record, msg.header.frame_id):
            self._output_pubs[topic.topic].publish(message)
        self._diagnostics.on_output(output)

    def _report(self) -> None:
        now_ns = self._now_ns()
        with self._lock:
            status = self._diagnostics.report(self._estimator.stats, now_ns)
        header = Header(stamp=self.get_clock().now().to_msg())
        self._diagnostics_pub.publish(DiagnosticArray(header=header, status=[status]))

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Accept an update only if the whole resulting configuration is valid."""
        try:
            flat = current_parameters(self)
            flat.update({item.name: plain_value(item.value) for item in parameters
                         if item.name in _PARAMETER_NAMES})
            configuration_from_flat(flat)
        except ConfigurationError as err:
            return SetParametersResult(successful=False, reason='; '.join(err.problems))
        except Exception as err:  # noqa: BLE001 -- refuse the update rather than raise
            return SetParametersResult(successful=False, reason=f'cannot validate: {err!r}')
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        """Put an accepted update in force: estimator, diagnostics period and hardware_id."""
        changed = sorted(item.name for item in parameters if item.name in _PARAMETER_NAMES)
        if not changed:
            return
        try:
            configuration = configuration_from_flat(current_parameters(self))
        except ConfigurationError as err:  # validated just before; keep the old one if not
            self.get_logger().error(f'parameter update not applied: {err}')
            return
        with self._lock:
            self._estimator.reconfigure(configuration.params, configuration.settings)
            self._diagnostics.hardware_id = (configuration.hardware_id
                                             or self.get_fully_qualified_name())
        if configuration.diagnostics_period_s != self._configuration.diagnostics_period_s:
            self.destroy_timer(self._diagnostics_timer)
            self._diagnostics_timer = self.create_timer(
                configuration.diagnostics_period_s, self._guarded('diagnostics', self._report))
        self._configuration = configuration
        self.get_logger().info(f'parameters updated: {", ".join(changed)}')


EXECUTORS = ('single', 'multi')
"""Executors ``--executor`` offers; ``single`` is the default. rclpy 7.1's experimental
EventsExecutor is left out: across processes it neither delivered outputs nor stopped on SIGINT
within 20 s here (and it busy-waits and ignores sim time)."""


def _make_executor(kind: str) -> Executor:
    if kind == 'multi':
        return MultiThreadedExecutor()
    return SingleThreadedExecutor()


def _usage_epilog() -> str:
    return '\n'.join([
        f'Node name: {NODE_NAME}. Topics (relative: a namespace or remap moves them):',
        '  in  engine_torque   tract_estimator_msgs/EngineTorque  sensor data (best effort)',
        '  in  gear            tract_estimator_msgs/GearState     sensor data',
        '  in  wheel_speeds    tract_estimator_msgs/WheelSpeeds   sensor data',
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
        '  tract node --ros-args -r __ns:=/car1 -r wheel_speeds:=ws_in -p use_sim_time:=true',
    ])


def _parse_options(prog: str, arguments: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog=prog, formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Live traction estimation: per-wheel loads, traction margin and torque '
                    'cap from engine torque, gear and wheel speeds. Arguments after --ros-args '
                    'go to ROS.',
        epilog=_usage_epilog())
    parser.add_argument('--executor', choices=EXECUTORS, default='single',
                        help='executor that spins the node (default: single; multi runs '
                             'the callbacks on a thread pool, one at a time)')
    return parser.parse_args(list(arguments))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT or shutdown; return the exit code.

    ``argv`` is the full command line, program name first (``sys.argv`` when None). Exit codes:
    0 after a clean shutdown or ``--help``, 1 for invalid parameters, 2 for invalid arguments.
    """
    arguments = list(sys.argv if argv is None else argv)
    prog = os.path.basename(arguments[0]) if arguments else ''
    if not prog or prog.endswith('.py'):  # python -m tract_estimator.ros.node
        prog = 'tract_estimator_node'
    try:
        non_ros = remove_ros_args(arguments)
        options = _parse_options(prog, non_ros[1:])
        rclpy.init(args=arguments)
    except SystemExit as done:  # --help, or an argparse error already printed
        return done.code if isinstance(done.code, int) else 2
    except Exception as err:  # noqa: BLE001 -- rcl's errors: bad --ros-args or params file
        print(f'{prog}: {err}', file=sys.stderr)
        return 2
    try:
        node = TractEstimatorNode()
    except ConfigurationError as err:
        rclpy.logging.get_logger(NODE_NAME).error(str(err))
        try_shutdown()
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):  # stopped while starting up
        try_shutdown()
        return 0
    executor = _make_executor(options.executor)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # rclpy's SIGINT handler shuts the context down; an executor caught between two waits
        # then fails to build its wait set. That is the shutdown asked for, not an error.
        if ok():
            raise
    finally:
        executor.shutdown()
        node.destroy_node()
        try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
