"""Live replay: a recorded bag played over DDS through the real node process, in lock-step.

The node runs as its own process (:class:`tract_estimator.player.process.NodeProcess`) with the
parameter file, ``use_sim_time`` and the bag's namespace. A player node in this process
publishes each input message's recorded CDR bytes, each preceded by ``/clock`` at the message's
log time (as ``ros2 bag play --clock`` does), and after every ``wheel_speeds`` message waits
until the node's three outputs stamped like it have arrived before it plays on. So nothing
depends on wall-clock pacing: the run is as fast as the node answers, and no input is sent
before the previous answer is in, which keeps the best-effort inputs from being lost.

``OUT.mcap`` has the layout of an offline replay: every input-bag message copied through, plus
the node's ``wheel_loads``, ``traction_state`` and ``torque_cap`` exactly as received (their
CDR bytes), each written with the log time of the wheel-speed message it answers. That is also
the sim time at receipt: the clock does not move on until the answer is in.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from tract_estimator_msgs.msg import EngineTorque, GearState, WheelSpeeds

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import BagReader, BagWriter, OfferedQos
from tract_estimator.messages.layouts import header_stamp_ns
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.messages.topics import topic_name
from tract_estimator.player.lockstep import (
    INPUT_SETTLE_S,
    InputPacer,
    await_answer,
    spin_until,
    time_msg,
    unmatched,
)
from tract_estimator.player.process import NodeProcess
from tract_estimator.replay.conversions import InputMessage, to_input
from tract_estimator.replay.offline import OUTPUTS_TYPES, BagCopier, TruthReader
from tract_estimator.replay.summary import ReplaySummary, SummaryAccumulator
from tract_estimator.replay.tables import ReplayLog
from tract_estimator.replay.topic_matching import find_topics
from tract_estimator.ros.conversions import OUTPUT_MESSAGE_TYPES, record_from_messages
from tract_estimator.runtime import GearSample, InputName, TorqueSample

DIAGNOSTICS_TOPIC = '/diagnostics'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'

_INPUT_TYPES: dict[InputName, type[Any]] = {
    InputName.ENGINE_TORQUE: EngineTorque,
    InputName.GEAR: GearState,
    InputName.WHEEL_SPEEDS: WheelSpeeds,
}
_OUTPUT_TYPES: dict[str, type[Any]] = {
    output.topic: OUTPUT_MESSAGE_TYPES[output.type_name] for output in OUTPUTS}
_CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
"""What rclpy's TimeSource subscribes ``/clock`` with."""
_OUTPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class LiveReplayError(RuntimeError):
    """The live replay could not go on: the node stopped answering, or exited."""


@dataclass(frozen=True, slots=True)
class LiveSettings:
    """How a live replay runs the node and paces the bag.

    Attributes:
        namespace: Namespace of the inputs to replay; None to accept the only one in the bag.
        response_timeout_s: Longest wait for the node's answer to one wheel-speed message,
            resends included [s].
        resend_after_s: Wait after which a step (its clock, inputs and wheel speeds) is sent
            again, in case a best-effort sample was lost [s].
        startup_timeout_s: Longest wait for the node to start and match every topic [s].
        settle_s: Time given to discovery after the topics matched on this side, before the
            first message [s]: matching is seen on each side separately, and a sample sent
            before the node's side has matched would be dropped.
        input_settle_s: Least time between a step's last torque or gear message and its
            wheel speeds [s] (:data:`~tract_estimator.player.lockstep.INPUT_SETTLE_S`): DDS does
            not order samples across topics; 0 for no pause.
        record_diagnostics: Also record the node's ``/diagnostics``, at the sim time of receipt.
        executor: The node's ``--executor``.
        ros_args: More ``--ros-args`` for the node (remaps, ``-p`` overrides).
    """

    namespace: str | None = None
    response_timeout_s: float = 10.0
    resend_after_s: float = 1.0
    startup_timeout_s: float = 30.0
    settle_s: float = 0.3
    input_settle_s: float = INPUT_SETTLE_S
    record_diagnostics: bool = False
    executor: str = 'single'
    ros_args: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class LiveReplaySummary:
    """What a live replay did, beside the summary an offline replay gives.

    Attributes:
        summary: Inputs, outputs, margins and load errors, as offline.
        resent_steps: Steps sent again because no answer came within ``resend_after_s``.
        diagnostics: ``/diagnostics`` messages recorded.
        node_exit_code: The node's exit code after it was stopped with SIGINT (0 is clean).
        elapsed_s: Wall time from starting the node to its exit [s].
        node_output: What the node wrote to standard output and error.
    """

    summary: ReplaySummary
    resent_steps: int
    diagnostics: int
    node_exit_code: int | None
    elapsed_s: float
    node_output: str = ''

    def live_text(self) -> str:
        """One line about the live run, to print after the summary."""
        return (f'live       node exit code {self.node_exit_code}; {self.resent_steps} steps '
                f'resent; {self.diagnostics} diagnostics recorded; {self.elapsed_s:.1f} s')

    def format_text(self) -> str:
        """The offline summary's lines plus :meth:`live_text`."""
        return f'{self.summary.format_text()}\n{self.live_text()}'

    def live_dict(self) -> dict[str, Any]:
        """The live run's own numbers as plain JSON-compatible data."""
        return {'node_exit_code': self.node_exit_code, 'resent_steps': self.resent_steps,
                'diagnostics': self.diagnostics, 'elapsed_s': self.elapsed_s}


@dataclass(slots=True)
class _Received:
    """Outputs of one topic that arrived and are not yet written: stamp -> CDR bytes."""

    by_stamp: dict[int, bytes] = field(default_factory=dict)


class _Player:
    """The player node: publishes clock and inputs, collects the node's outputs."""

    def __init__(self, context: Context, namespace: str, *, record_diagnostics: bool,
                 input_settle_s: float = INPUT_SETTLE_S) -> None:
        self.node = Node('tract_replay_player', context=context,
                         start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.clock_pub = self.node.create_publisher(Clock, '/clock', _CLOCK_QOS)
        self.pacer = InputPacer(self.spin, input_settle_s)
        self.input_pubs = {
            name: self.node.create_publisher(message_type, topic_name(namespace, name.value),
                                             qos_profile_sensor_data)
            for name, message_type in _INPUT_TYPES.items()}
        self.received = {relative: _Received() for relative in _OUTPUT_TYPES}
        self.answered: set[int] = set()
        self.subscriptions = [
            self.node.create_subscription(
                _OUTPUT_TYPES[relative], topic_name(namespace, relative),
                self._collector(relative), _OUTPUT_QOS, raw=True)
            for relative in _OUTPUT_TYPES]
        self.diagnostics: list[bytes] = []
        if record_diagnostics:
            self.subscriptions.append(self.node.create_subscription(
                DiagnosticArray, DIAGNOSTICS_TOPIC, self.diagnostics.append,
                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE), raw=True))

    def _collector(self, relative: str) -> Callable[[bytes], None]:
        received = self.received[relative].by_stamp
        message_type = _OUTPUT_TYPES[relative]

        def collect(data: bytes) -> None:
            stamp = header_stamp_ns(deserialize_message(data, message_type))
            if stamp not in self.answered:  # a late duplicate of a resent step is dropped
                received.setdefault(stamp, data)
        return collect

    def connected(self) -> bool:
        """Whether every publisher and subscription has matched the node's, on this side."""
        publishers = {name.value: pub for name, pub in self.input_pubs.items()}
        return not unmatched({'/clock': self.clock_pub, **publishers}, self.subscriptions)

    def spin(self, timeout_s: float) -> None:
        """Run the callbacks that are ready, waiting at most ``timeout_s``."""
        self.executor.spin_once(timeout_sec=timeout_s)

    def publish(self, name: InputName, log_time_ns: int, data: bytes) -> None:
        """``/clock`` at the message's log time, then the message's recorded bytes.

        Wheel speeds wait until ``input_settle_s`` has passed since the last torque or gear.
        """
        wheel_speeds = name is InputName.WHEEL_SPEEDS
        if wheel_speeds:
            self.pacer.before_wheel_speeds()
        self.clock_pub.publish(Clock(clock=time_msg(log_time_ns)))
        self.input_pubs[name].publish(data)
        if not wheel_speeds:
            self.pacer.sent_input()

    def take_answer(self, stamp_ns: int | None) -> dict[str, bytes] | None:
        """The three outputs stamped ``stamp_ns`` (the first complete set when None)."""
        stamps = [set(self.received[relative].by_stamp) for relative in _OUTPUT_TYPES]
        complete = set.intersection(*stamps)
        if stamp_ns is None:
            if not complete:
                return None
            stamp_ns = min(complete)
        elif stamp_ns not in complete:
            return None
        self.answered.add(stamp_ns)
        return {relative: self.received[relative].by_stamp.pop(stamp_ns)
                for relative in _OUTPUT_TYPES}

    def close(self) -> None:
        """Destroy the node and the executor."""
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()


def _domain_id(env: Mapping[str, str] | None) -> int | None:
    value = (env if env is not None else os.environ).get('ROS_DOMAIN_ID', '')
    return int(value) if value.strip().isdigit() else None


def replay_live(bag_path: str | os.PathLike[str], params_file: str | os.PathLike[str],
                out_path: str | os.PathLike[str], *,
                settings: LiveSettings | None = None,
                env: Mapping[str, str] | None = None,
                log: ReplayLog | None = None,
                progress: Callable[[float], None] | None = None,
                should_stop: Callable[[], bool] | None = None) -> LiveReplaySummary:
    """Play ``bag_path`` through the node process and record its outputs into ``out_path``.

    Args:
        bag_path: An MCAP file or rosbag2 directory with the three inputs.
        params_file: The node's ROS parameter file (``--params-file``).
        out_path: The MCAP file to write; its parent directories are created.
        settings: Namespace, timeouts, diagnostics and the node's options.
        env: Environment of the node process (``os.environ`` when None). Nothing is forced:
            ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` are the caller's choice.
            The player in this process uses the same ``ROS_DOMAIN_ID``; its discovery range
            is this process's environment.
        log: Filled with every input, output and truth sample (for CSV and plots) if given.
            The ``torque_cap`` table's torque and gear are the latest ones sent to the node.
        progress: Called with the fraction of messages done, now and then.
        should_stop: Polled before each message and while waiting; when it returns True the
            replay stops, the output is finished and the summary says ``interrupted``.

    Returns:
        The summary of the run, with the node's exit code.

    Raises:
        BagError: The bag is unreadable or lacks the inputs (before anything starts).
        NodeProcessError: The node exited at start-up (its output says why: a bad parameter
            file, ...), or did not match the topics in time.
        LiveReplayError: The node stopped answering or exited during the replay; ``out_path``
            is then a valid MCAP of everything before.
    """
    settings = settings or LiveSettings()
    bag, out = Path(bag_path), Path(out_path)
    if out.exists() and bag.exists() and out.resolve() == bag.resolve():
        raise BagError(f'{out}: the output would overwrite the input bag')
    stop = should_stop or (lambda: False)
    started = time.monotonic()
    with BagReader(bag) as reader:
        topics = find_topics(reader.channels, source=str(bag), namespace=settings.namespace)
        inputs = {topic: InputName(relative) for relative, topic in topics.inputs.items()}
        truth = TruthReader(reader, topics.truth, source=bag)
        summary = SummaryAccumulator(compare_truth='truth/wheel_loads' in topics.truth)
        outputs = {relative: topic_name(topics.namespace, relative) for relative in _OUTPUT_TYPES}
        node_namespace = topic_name(topics.namespace, 'x')[:-2] or '/'
        process = NodeProcess(
            params_file, env=env, executor=settings.executor,
            ros_args=('-p', 'use_sim_time:=true', '-r', f'__ns:={node_namespace}',
                      *settings.ros_args))
        context = Context()
        rclpy.init(context=context, domain_id=_domain_id(env),
                   signal_handler_options=SignalHandlerOptions.NO)
        player: _Player | None = None
        try:
            player = _Player(context, topics.namespace,
                             record_diagnostics=settings.record_diagnostics,
                             input_settle_s=settings.input_settle_s)
            with process:
                # A stop request ends the wait too; the loop below then stops at once.
                process.wait_until(lambda: player.connected() or stop(), spin=player.spin,
                                   timeout_s=settings.startup_timeout_s,
                                   what='connected to the player')
                spin_until(time.monotonic() + settings.settle_s, player.spin)
                run = _LockStep(reader, player, process, settings, summary, log, stop)
                out.parent.mkdir(parents=True, exist_ok=True)
                with BagWriter(out) as writer:
                    run.play(writer, inputs, truth, outputs, progress)
            node_exit_code = process.returncode
            node_output = process.output()
        finally:
            process.close()
            if player is not None:
                player.close()
            context.try_shutdown()
            context.destroy()
    result = summary.summary(bag=str(bag), output=str(out), namespace=topics.namespace,
                             interrupted=run.interrupted)
    return LiveReplaySummary(summary=result, resent_steps=run.resent_steps,
                             diagnostics=run.diagnostics, node_exit_code=node_exit_code,
                             elapsed_s=time.monotonic() - started, node_output=node_output)


class _LockStep:
    """The replay loop: copy, publish, wait for each answer, write."""

    def __init__(self, reader: BagReader, player: _Player, process: NodeProcess,
                 settings: LiveSettings, summary: SummaryAccumulator, log: ReplayLog | None,
                 stop: Callable[[], bool]) -> None:
        self.reader, self.player, self.process = reader, player, process
        self.settings, self.summary, self.log, self.stop = settings, summary, log, stop
        self.interrupted = False
        self.resent_steps = 0
        self.diagnostics = 0
        self.sim_time_ns = 0
        self.torque_nm = 0.0
        self.gear = 0

    def play(self, writer: BagWriter, inputs: dict[str, InputName], truth: TruthReader,
             outputs: dict[str, str], progress: Callable[[float], None] | None) -> None:
        """Replay every message of the bag into ``writer``."""
        reader, summary, log = self.reader, self.summary, self.log
        copier = BagCopier(reader, writer, set(outputs.values()))
        output_ids = {relative: writer.add_topic(topic, OUTPUTS_TYPES[relative],
                                                 qos=OfferedQos.RELIABLE)
                      for relative, topic in outputs.items()}
        diagnostics_id = (writer.add_topic(DIAGNOSTICS_TOPIC, DIAGNOSTICS_TYPE,
                                           qos=OfferedQos.RELIABLE)
                          if self.settings.record_diagnostics else None)
        step: list[tuple[InputName, int, bytes]] = []
        for message in copier.messages(progress=progress, should_stop=self.stop):
            channel = message.channel
            summary.copied_messages += 1
            name = inputs.get(channel.topic)
            if name is not None:
                raw = reader.decode(message)
                decoded = to_input(name, raw, message.log_time_ns, topic=channel.topic)
                summary.add_input(decoded)
                if log is not None:
                    log.add_input(decoded)
                self._remember(decoded)
                step.append((name, message.log_time_ns, message.data))
                self.sim_time_ns = message.log_time_ns
                self.player.publish(name, message.log_time_ns, message.data)
                if name is InputName.WHEEL_SPEEDS:
                    answer = self._wait_for_answer(step, decoded, header_stamp_ns(raw))
                    step = []
                    if answer is None:
                        self.interrupted = True
                        break
                    for relative, data in answer.items():
                        writer.write(output_ids[relative], message.log_time_ns, data)
                    record = record_from_messages(
                        {relative: deserialize_message(data, _OUTPUT_TYPES[relative])
                         for relative, data in answer.items()},
                        engine_torque_nm=self.torque_nm, gear=self.gear)
                    summary.add_output(record)
                    if log is not None:
                        log.add_output(message.log_time_ns, record)
            elif channel.topic in truth.relative:
                truth.take(message, None, summary, log)
            self._write_diagnostics(writer, diagnostics_id)
        self._write_diagnostics(writer, diagnostics_id)
        self.interrupted = self.interrupted or copier.interrupted
        if progress is not None and not self.interrupted:
            progress(1.0)

    def _remember(self, message: InputMessage) -> None:
        sample = message.sample
        if isinstance(sample, TorqueSample):
            self.torque_nm = sample.torque_nm
        elif isinstance(sample, GearSample):
            self.gear = sample.gear

    def _write_diagnostics(self, writer: BagWriter, channel_id: int | None) -> None:
        received = self.player.diagnostics
        if channel_id is None or not received:
            return
        for data in received:
            writer.write(channel_id, self.sim_time_ns, data)
        self.diagnostics += len(received)
        received.clear()

    def _wait_for_answer(self, step: list[tuple[InputName, int, bytes]],
                         wheel_speeds: InputMessage, stamp_ns: int) -> dict[str, bytes] | None:
        """The node's outputs for the step's wheel speeds; None when asked to stop.

        A wheel-speed message with a zero header stamp is answered with the node's clock
        instead (the sim time just published): then the first complete set is taken.
        """
        expected = stamp_ns or None
        settings, player = self.settings, self.player

        def resend() -> None:
            for name, log_time_ns, data in step:
                player.publish(name, log_time_ns, data)
            self.resent_steps += 1

        def exited() -> LiveReplayError:
            return LiveReplayError(str(self.process.exit_error(
                f'during the replay (at log time {wheel_speeds.log_time_ns} ns)')))

        def timed_out(sends: int) -> LiveReplayError:
            return LiveReplayError(
                f'the node did not answer the wheel_speeds message at log time '
                f'{wheel_speeds.log_time_ns} ns (stamp {wheel_speeds.sample.stamp_ns} ns) '
                f'within {settings.response_timeout_s:g} s, sent {sends} times')

        return await_answer(
            lambda: player.take_answer(expected), process=self.process, spin=player.spin,
            timeout_s=settings.response_timeout_s, resend_after_s=settings.resend_after_s,
            resend=resend, exited=exited, timed_out=timed_out, should_stop=self.stop)
