"""``--live``: the closed loop through DDS, with the real estimator node as a separate process.

The simulator side is an rclpy node in this process. At each control instant it publishes
``/clock`` (the node runs with ``use_sim_time``), then ``engine_torque``, ``gear`` (when due)
and ``wheel_speeds``, all stamped with the instant, and waits until the node's
``wheel_loads``, ``traction_state`` and ``torque_cap`` with that stamp have arrived; only then
does the controller act and the car move on. This lock-step makes a live run deterministic:
the node's Estimator sees the same samples in the same order as the in-process one, so its
outputs are bitwise the same (they are compared at every instant, see :class:`ShadowedLink`).

DDS does not order samples across topics, so the wheel speeds follow the torque and gear after
``input_settle_s`` (:data:`~tract_estimator.player.lockstep.INPUT_SETTLE_S`, 1 ms): that keeps the
node from taking an instant's wheel speeds before its torque, which would answer with the
previous torque (see :mod:`tract_estimator.player.lockstep`, shared with ``tract replay --live``).

Inputs are best effort (sensor-data QoS, as the node subscribes them), so a sample can be lost
while discovery settles: when no answer has come after ``resend_after_s``, the instant's inputs
are sent again (the same messages: the estimator's state does not change by a repeat). After
``reply_timeout_s`` without an answer, or if the node exits, :class:`LiveLoopError` says so,
with the end of the node's output.

The node runs in a :class:`~tract_estimator.player.process.NodeProcess`, as for a live replay.

Nothing here sets ``ROS_DOMAIN_ID`` or ``ROS_AUTOMATIC_DISCOVERY_RANGE``: both processes take
them from the environment.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.player.lockstep import (
    INPUT_SETTLE_S,
    InputPacer,
    await_answer,
    time_msg,
    unmatched,
)
from tract_estimator.player.process import NodeProcess, NodeProcessError
from tract_estimator.prototype.controllers import EstimatorState, WheelQuad
from tract_estimator.prototype.errors import LiveLoopError
from tract_estimator.ros.conversions import record_from_messages

if TYPE_CHECKING:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from tract_estimator.prototype.loop import EstimatorLink

DEFAULT_NAMESPACE = '/tract_prototype'
STARTUP_TIMEOUT_S = 30.0
"""Longest wait for the node process to start and match every topic [s]."""
REPLY_TIMEOUT_S = 5.0
"""Longest wait for the node's outputs of one instant [s]."""
RESEND_AFTER_S = 0.2
"""Wait before an instant's inputs are sent again [s]."""
NODE_STOP_TIMEOUT_S = 5.0
"""How long the node gets to exit after SIGINT before it is killed [s]."""
FRAME_ID = 'base_link'
_SPIN_S = 0.001


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


class LiveLink:
    """An :class:`~tract_estimator.prototype.loop.EstimatorLink` to the node through DDS.

    Build it with :func:`live_link`, which also starts the node.

    Args:
        node: This side's node, which gets the publishers and subscriptions.
        executor: The executor spinning ``node``.
        process: The estimator node, started.
        reply_timeout_s: Longest wait for one instant's outputs [s].
        resend_after_s: Wait before an instant's inputs are sent again [s].
        input_settle_s: Least time between an instant's torque/gear and its wheel speeds [s].

    Attributes:
        resends: How many times an instant's inputs had to be sent again.
    """

    def __init__(self, node: Node, executor: SingleThreadedExecutor, process: NodeProcess, *,
                 reply_timeout_s: float = REPLY_TIMEOUT_S,
                 resend_after_s: float = RESEND_AFTER_S,
                 input_settle_s: float = INPUT_SETTLE_S) -> None:
        """Create the publishers and subscriptions on ``node``."""
        from rclpy.qos import (
            DurabilityPolicy,
            HistoryPolicy,
            QoSProfile,
            ReliabilityPolicy,
            qos_profile_sensor_data,
        )
        from rosgraph_msgs.msg import Clock
        from tract_estimator_msgs.msg import EngineTorque, GearState, WheelSpeeds

        from tract_estimator.ros.conversions import OUTPUT_MESSAGE_TYPES

        self._node, self._executor, self._process = node, executor, process
        self.reply_timeout_s, self.resend_after_s = reply_timeout_s, resend_after_s
        self.resends = 0
        self._last_gear = 0
        self._pacer = InputPacer(self._spin, input_settle_s)
        self._types = {'clock': Clock, 'engine_torque': EngineTorque, 'gear': GearState,
                       'wheel_speeds': WheelSpeeds}
        reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
        self._publishers = {
            'clock': node.create_publisher(Clock, '/clock', reliable),
            'engine_torque': node.create_publisher(EngineTorque, 'engine_torque',
                                                   qos_profile_sensor_data),
            'gear': node.create_publisher(GearState, 'gear', qos_profile_sensor_data),
            'wheel_speeds': node.create_publisher(WheelSpeeds, 'wheel_speeds',
                                                  qos_profile_sensor_data),
        }
        self._received: dict[str, dict[int, Any]] = {output.topic: {} for output in OUTPUTS}
        self._subscriptions = [
            node.create_subscription(OUTPUT_MESSAGE_TYPES[output.type_name], output.topic,
                                     self._receiver(output.topic), reliable)
            for output in OUTPUTS]

    def _receiver(self, topic: str) -> Any:
        store = self._received[topic]

        def receive(message: Any) -> None:
            store[_stamp_ns(message.header)] = message
        return receive

    def _spin(self, timeout_s: float) -> None:
        self._executor.spin_once(timeout_sec=timeout_s)

    def _exit_error(self, doing: str) -> LiveLoopError:
        return LiveLoopError(f'the estimator node exited (code {self._process.returncode}) '
                             f'{doing}; its output:\n{self._process.output_tail()}')

    def wait_for_node(self, timeout_s: float = STARTUP_TIMEOUT_S) -> None:
        """Wait until the node subscribes every input and ``/clock`` and publishes its outputs.

        Raises:
            LiveLoopError: The node exited, or did not match within ``timeout_s``.
        """
        def missing() -> list[str]:
            return unmatched(self._publishers, self._subscriptions)

        try:
            self._process.wait_until(lambda: not missing(), spin=self._spin,
                                     timeout_s=timeout_s, what='matched')
        except NodeProcessError as err:
            if self._process.poll() is not None:
                raise self._exit_error('while starting') from err
            raise LiveLoopError(
                f'the estimator node did not match {", ".join(missing())} within '
                f'{timeout_s:g} s (same ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE in '
                f'both processes?); its output:\n{self._process.output_tail()}') from err

    def _messages(self, stamp_ns: int, torque_nm: float, gear: int | None,
                  wheel_speeds_radps: WheelQuad) -> list[tuple[str, Any]]:
        from std_msgs.msg import Header

        stamp = time_msg(stamp_ns)
        header = Header(stamp=stamp, frame_id=FRAME_ID)
        types = self._types
        front_left, front_right, rear_left, rear_right = wheel_speeds_radps
        messages: list[tuple[str, Any]] = [
            ('clock', types['clock'](clock=stamp)),
            ('engine_torque', types['engine_torque'](header=header, torque_nm=torque_nm))]
        if gear is not None:
            messages.append(('gear', types['gear'](header=header, gear=gear)))
        messages.append(('wheel_speeds', types['wheel_speeds'](
            header=header, front_left=front_left, front_right=front_right,
            rear_left=rear_left, rear_right=rear_right)))
        return messages

    def exchange(self, stamp_ns: int, torque_nm: float, gear: int | None,
                 wheel_speeds_radps: WheelQuad) -> EstimatorState:
        """Publish one instant's clock and inputs; the node's outputs with that stamp.

        Raises:
            LiveLoopError: No answer within ``reply_timeout_s``, or the node exited.
        """
        messages = self._messages(stamp_ns, torque_nm, gear, wheel_speeds_radps)
        self._publish(messages)
        received = self._received

        def take() -> dict[str, Any] | None:
            if not all(stamp_ns in store for store in received.values()):
                return None
            return {topic: store.pop(stamp_ns) for topic, store in received.items()}

        def resend() -> None:
            self._publish(messages[1:])
            self.resends += 1

        def timed_out(sends: int) -> LiveLoopError:
            return LiveLoopError(
                f'the estimator node sent no outputs for stamp {stamp_ns} ns within '
                f'{self.reply_timeout_s:g} s (inputs sent {sends} times); its '
                f'output:\n{self._process.output_tail()}')

        answer = await_answer(
            take, process=self._process, spin=self._spin, timeout_s=self.reply_timeout_s,
            resend_after_s=self.resend_after_s, resend=resend, timed_out=timed_out,
            exited=lambda: self._exit_error(f'before answering stamp {stamp_ns} ns'),
            spin_s=_SPIN_S)
        assert answer is not None  # no stop request here
        for store in received.values():  # late repeats of earlier instants
            for old in [key for key in store if key < stamp_ns]:
                del store[old]
        self._last_gear = gear if gear is not None else self._last_gear
        return record_from_messages(answer, engine_torque_nm=torque_nm, gear=self._last_gear)

    def _publish(self, messages: list[tuple[str, Any]]) -> None:
        """Publish in order, the wheel speeds :data:`INPUT_SETTLE_S` after the torque/gear."""
        pacer, publishers = self._pacer, self._publishers
        for name, message in messages:
            if name == 'wheel_speeds':
                pacer.before_wheel_speeds()
            publishers[name].publish(message)
            if name in ('engine_torque', 'gear'):
                pacer.sent_input()


class ShadowedLink:
    """A link whose answers are compared, instant by instant, with another estimator's.

    The loop obeys ``primary`` (the node); ``shadow`` (the in-process Estimator) is fed the
    same inputs, and every instant whose outputs differ in any bit is counted.

    Attributes:
        compared: Instants compared.
        mismatches: Instants whose outputs differed.
        first_mismatch_ns: Stamp of the first that differed, None if none did.
    """

    def __init__(self, primary: EstimatorLink, shadow: EstimatorLink) -> None:
        """Wrap the two links."""
        self.primary, self.shadow = primary, shadow
        self.compared = 0
        self.mismatches = 0
        self.first_mismatch_ns: int | None = None

    def exchange(self, stamp_ns: int, torque_nm: float, gear: int | None,
                 wheel_speeds_radps: WheelQuad) -> EstimatorState:
        """The primary's answer, after comparing it with the shadow's."""
        answer = self.primary.exchange(stamp_ns, torque_nm, gear, wheel_speeds_radps)
        expected = self.shadow.exchange(stamp_ns, torque_nm, gear, wheel_speeds_radps)
        self.compared += 1
        if answer != expected:
            self.mismatches += 1
            if self.first_mismatch_ns is None:
                self.first_mismatch_ns = stamp_ns
        return answer


@contextmanager
def live_link(params_file: str | os.PathLike[str], *, namespace: str = DEFAULT_NAMESPACE,
              startup_timeout_s: float = STARTUP_TIMEOUT_S,
              reply_timeout_s: float = REPLY_TIMEOUT_S,
              input_settle_s: float = INPUT_SETTLE_S) -> Iterator[LiveLink]:
    """Start the node on ``params_file`` and yield a link to it, matched and ready.

    The node and this side's rclpy context are shut down on leaving the block. The timeouts
    and ``input_settle_s`` are those of :class:`LiveLink`.

    Raises:
        LiveLoopError: The node did not start or match in time.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    process = NodeProcess(params_file, ros_args=('-r', f'__ns:={namespace}',
                                                 '-p', 'use_sim_time:=true'),
                          stop_timeout_s=NODE_STOP_TIMEOUT_S)
    try:
        process.start()
    except NodeProcessError as err:
        raise LiveLoopError(str(err)) from err
    try:
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = rclpy.create_node('tract_prototype_sim', namespace=namespace,
                                     context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            try:
                link = LiveLink(node, executor, process, reply_timeout_s=reply_timeout_s,
                                input_settle_s=input_settle_s)
                link.wait_for_node(startup_timeout_s)
                yield link
            finally:
                executor.shutdown()
                node.destroy_node()
        finally:
            context.try_shutdown()
            context.destroy()
    finally:
        process.close()
