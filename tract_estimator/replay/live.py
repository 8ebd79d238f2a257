"""Live replay: a recorded bag played over DDS through the real node process, in lock-step.

The node runs as its own process with the parameter file, ``use_sim_time`` and the bag's
namespace, fed by the live player (:class:`tract_estimator.player.lockstep.LockstepPlayer`,
shared with ``tract prototype --live``): it publishes each input message's recorded CDR bytes,
each preceded by ``/clock`` at the message's log time (as ``ros2 bag play --clock`` does), and
after every ``wheel_speeds`` message waits until the node's outputs stamped like it have
arrived before it plays on. So nothing depends on wall-clock pacing: the run is as fast as the
node answers, and no input is sent before the previous answer is in, which keeps the
best-effort inputs from being lost.

Each input is published on the topic the node subscribes to (``inputs.<input>.topic`` of the
parameter file, under the namespace; the ``--remap`` rules rename the bag's topics to those) in
the bag's type, which is the one ``inputs.<input>.type`` names: the node converts a standard
type itself. A headerless input (``std_msgs``) is stamped by the node with its clock at receipt,
the sim time just published; the player sends its ``/clock`` first
(:class:`~tract_estimator.player.lockstep.InputRoute`).

``OUT.mcap`` has the layout of an offline replay: every input-bag message copied through, plus
the node's outputs (:data:`~tract_estimator.messages.outputs.OUTPUTS`) exactly as received
(their CDR bytes), each written with the log time of the wheel-speed message it answers. That
is also the sim time at receipt: the clock does not move on until the answer is in.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from tract_estimator.bag.mcap_bag import BagReader, BagWriter, OfferedQos
from tract_estimator.bag.output import OutputSet, check_output
from tract_estimator.config.inputs import InputsConfig, load_inputs
from tract_estimator.config.params_file import load_params
from tract_estimator.messages.layouts import header_stamp_ns
from tract_estimator.messages.topics import topic_name
from tract_estimator.player.errors import LiveRunError
from tract_estimator.player.lockstep import (
    DIAGNOSTICS_TOPIC,
    InputRoute,
    LiveSettings,
    LockstepPlayer,
)
from tract_estimator.replay.conversions import InputMessage, to_input
from tract_estimator.replay.offline import OUTPUTS_TYPES, BagCopier, TruthReader
from tract_estimator.replay.summary import ReplaySummary, SummaryAccumulator, SummarySettings
from tract_estimator.replay.tables import DiagnosticRow, ReplayLog
from tract_estimator.replay.topic_matching import BagTopics, TopicRemap, find_topics
from tract_estimator.ros.conversions import INPUT_MESSAGE_TYPES, message_class
from tract_estimator.runtime import GearSample, InputName, TorqueSample

__all__ = ['LiveReplayError', 'LiveReplaySummary', 'LiveSettings', 'replay_live']

DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'

LiveReplayError = LiveRunError
"""The error of a live replay that could not go on, another name of
:class:`~tract_estimator.player.errors.LiveRunError` kept for existing callers."""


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


def input_routes(topics: BagTopics, inputs: InputsConfig) -> dict[InputName, InputRoute]:
    """Where the player publishes each input: the topic it plays as, in the bag's type.

    The bag's type is the one ``inputs.<input>.type`` names (:func:`find_topics` checked it).
    """
    routes: dict[InputName, InputRoute] = {}
    for name in InputName:
        input_type = inputs.type_of(name)
        message_type = (INPUT_MESSAGE_TYPES[name] if input_type.native
                        else message_class(input_type.value))
        routes[name] = InputRoute(topic=topics.played[name.value], message_type=message_type,
                                  stamped=input_type.stamped)
    return routes


def replay_live(bag_path: str | os.PathLike[str], params_file: str | os.PathLike[str],
                out_path: str | os.PathLike[str], *,
                settings: LiveSettings | None = None,
                summary_settings: SummarySettings | None = None,
                remaps: Sequence[TopicRemap] = (),
                env: Mapping[str, str] | None = None,
                log: ReplayLog | None = None,
                progress: Callable[[float], None] | None = None,
                should_stop: Callable[[], bool] | None = None,
                output_set: OutputSet | None = None) -> LiveReplaySummary:
    """Play ``bag_path`` through the node process and record its outputs into ``out_path``.

    Args:
        bag_path: An MCAP file or rosbag2 directory with the three inputs.
        params_file: The node's ROS parameter file (``--params-file``).
        out_path: The MCAP file to write; its parent directories are created. It must not be
            a file of the input bag or the parameter file, nor lie in an input bag directory.
        settings: The namespace of the inputs to replay (None to accept the only one in the
            bag), timeouts, diagnostics and the node's options.
        summary_settings: What the summary counts as wheelspin and as a friction drop.
        remaps: ``FROM:=TO`` rules: the bag's topic FROM plays as TO. The inputs are found by
            the ``inputs.*`` of ``params_file``, which the node reads too.
        env: Environment of the node process (``os.environ`` when None). Nothing is forced:
            ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` are the caller's choice.
            The player in this process uses the same ``ROS_DOMAIN_ID``; its discovery range
            is this process's environment.
        log: Filled with every input, output and truth sample (for CSV and plots) if given,
            and with the node's ``/diagnostics`` (whether or not ``record_diagnostics`` also
            writes them into ``out_path``). The ``torque_cap`` table's torque and gear are the
            latest ones sent to the node.
        progress: Called with the fraction of messages done, now and then.
        should_stop: Polled before each message and while waiting; when it returns True the
            replay stops, the output is finished and renamed into place, and the summary says
            ``interrupted``.
        output_set: Stage ``out_path`` in this set (renamed into place when the caller commits
            it) instead of renaming it when the replay ends.

    Returns:
        The summary of the run, with the node's exit code.

    Raises:
        ParameterFileError: The parameter file's ``inputs.*`` are invalid.
        BagError: The bag is unreadable or lacks the inputs (before anything starts).
        ParameterFileError: ``params_file`` does not give valid vehicle parameters (the
            summary needs the driven wheels and the prior friction; before anything starts).
        NodeRefusedError: The node exited at start-up refusing its parameter file (its output
            says why).
        LiveRunError: The node could not start or match the topics in time, or stopped
            answering or exited during the replay. As after any error, ``out_path`` is not
            written (an existing file is left untouched).
        OutputError: ``out_path`` is (or lies in) the input or the parameter file, or cannot
            be written.
    """
    settings = settings or LiveSettings()
    bag, out = Path(bag_path), Path(out_path)
    check_output(out, inputs=(bag, params_file))
    stop = should_stop or (lambda: False)
    started = time.monotonic()
    config = load_inputs(Path(params_file))
    with BagReader(bag) as reader:
        topics = find_topics(reader.channels, source=str(bag), namespace=settings.namespace,
                             inputs=config, remaps=remaps)
        inputs = {topic: InputName(relative) for relative, topic in topics.inputs.items()}
        truth = TruthReader(reader, topics.truth, source=bag)
        summary = SummaryAccumulator.for_params(
            load_params(Path(params_file)), compare_truth='truth/wheel_loads' in topics.truth,
            settings=summary_settings)
        outputs = {relative: topic_name(topics.namespace, relative) for relative in OUTPUTS_TYPES}
        # The player collects /diagnostics for the bag (record_diagnostics) or for the log.
        player = LockstepPlayer(params_file, topics.namespace,
                                settings=replace(settings, namespace=topics.namespace,
                                                 record_diagnostics=settings.record_diagnostics
                                                 or log is not None),
                                env=env, should_stop=stop, node_name='tract_replay_player',
                                routes=input_routes(topics, config))
        with player:
            run = _ReplayLoop(reader, player, summary, log, stop, config,
                              record_diagnostics=settings.record_diagnostics)
            with BagWriter(out, inputs=(bag, params_file), output_set=output_set) as writer:
                run.play(writer, inputs, truth, outputs, progress)
    result = summary.summary(bag=str(bag), output=str(out), namespace=topics.namespace,
                             interrupted=run.interrupted)
    return LiveReplaySummary(summary=result, resent_steps=player.resent_steps,
                             diagnostics=run.diagnostics, node_exit_code=player.node_exit_code,
                             elapsed_s=time.monotonic() - started,
                             node_output=player.node_output)


class _ReplayLoop:
    """The replay loop: copy, send each input, wait for each answer, write."""

    def __init__(self, reader: BagReader, player: LockstepPlayer, summary: SummaryAccumulator,
                 log: ReplayLog | None, stop: Callable[[], bool], inputs: InputsConfig, *,
                 record_diagnostics: bool) -> None:
        self.reader, self.player = reader, player
        self.adapters = inputs.adapters
        self.record_diagnostics = record_diagnostics
        self.summary, self.log, self.stop = summary, log, stop
        self.interrupted = False
        self.diagnostics = 0
        self.sim_time_ns = 0
        self.torque_nm = 0.0
        self.gear = 0

    def play(self, writer: BagWriter, inputs: dict[str, InputName], truth: TruthReader,
             outputs: dict[str, str], progress: Callable[[float], None] | None) -> None:
        """Replay every message of the bag into ``writer``."""
        reader, summary, log, player = self.reader, self.summary, self.log, self.player
        copier = BagCopier(reader, writer, set(outputs.values()))
        output_ids = {relative: writer.add_topic(topic, OUTPUTS_TYPES[relative],
                                                 qos=OfferedQos.RELIABLE)
                      for relative, topic in outputs.items()}
        diagnostics_id = (writer.add_topic(DIAGNOSTICS_TOPIC, DIAGNOSTICS_TYPE,
                                           qos=OfferedQos.RELIABLE)
                          if self.record_diagnostics else None)
        for message in copier.messages(progress=progress, should_stop=self.stop):
            channel = message.channel
            summary.copied_messages += 1
            name = inputs.get(channel.topic)
            if name is not None:
                raw = reader.decode(message)
                decoded = to_input(name, raw, message.log_time_ns, topic=channel.topic,
                                   adapters=self.adapters)
                summary.add_input(decoded)
                if log is not None:
                    log.add_input(decoded)
                self._remember(decoded)
                self.sim_time_ns = message.log_time_ns
                player.send(name, message.log_time_ns, message.data)
                if name is InputName.WHEEL_SPEEDS:
                    # A zero stamp is answered on the node's clock: take the first complete set.
                    answer = player.await_answer(
                        header_stamp_ns(raw) or None,
                        what=f'the wheel_speeds message at log time {message.log_time_ns} ns '
                             f'(stamp {decoded.sample.stamp_ns} ns)')
                    if answer is None:
                        self.interrupted = True
                        break
                    for relative, data in answer.data.items():
                        writer.write(output_ids[relative], message.log_time_ns, data)
                    record = answer.record(engine_torque_nm=self.torque_nm, gear=self.gear)
                    summary.add_output(record)
                    if log is not None:
                        log.add_output(message.log_time_ns, record)
            elif channel.topic in truth.relative:
                truth.take(message, summary, log)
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
        """Record the diagnostics received: into the bag (``--diagnostics``) and the log."""
        if channel_id is None and self.log is None:
            return
        received = self.player.take_diagnostics()
        for data in received:
            if channel_id is not None:
                writer.write(channel_id, self.sim_time_ns, data)
            if self.log is not None:
                _log_diagnostics(self.log, self.sim_time_ns, data)
        if channel_id is not None:
            self.diagnostics += len(received)


def _log_diagnostics(log: ReplayLog, log_time_ns: int, data: bytes) -> None:
    """One row per status of a ``DiagnosticArray`` (CDR) into the log."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    message = deserialize_message(data, DiagnosticArray)
    stamp = header_stamp_ns(message)
    for status in message.status:
        level = status.level
        log.add_diagnostic(DiagnosticRow(
            log_time_ns=log_time_ns, stamp_ns=stamp, name=str(status.name),
            hardware_id=str(status.hardware_id),
            level=level[0] if isinstance(level, bytes) else int(level),
            message=str(status.message),
            values=tuple((str(pair.key), str(pair.value)) for pair in status.values)))
