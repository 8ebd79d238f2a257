"""Offline replay: a recorded bag through the same Estimator as the node, into a new bag.

Messages are taken in log-time order. Each input is converted to its runtime sample and given to
:class:`~tract_estimator.runtime.Estimator` exactly as the node's callbacks do; each wheel-speed
message yields one set of outputs, written on ``wheel_loads``, ``traction_state`` and
``torque_cap`` (under the inputs' namespace) with the wheel-speed message's log time and header
stamp. Every message of the input bag is copied through unchanged (same bytes, schema and
channel metadata), except messages on the output topics, which the new outputs replace.
Nothing depends on the wall clock, so a replay is deterministic.

The inputs are found by the topics and types of the parameter file's ``inputs.*``, after the
``--remap`` rules (:mod:`tract_estimator.replay.topic_matching`); inputs in a standard type are
converted by the same adapters as in the node, those without a header stamped with their log
time. Inputs and truth whose schema is our installed definition are read straight from their CDR
bytes (:func:`tract_estimator.messages.cdr.decode`); anything else goes through ``mcap_ros2``.
The summary is kept as running totals
(:class:`~tract_estimator.replay.summary.SummaryAccumulator`), so memory stays flat however
long the bag; a caller's :class:`~tract_estimator.replay.tables.ReplayLog` also gets every row,
for CSV files and plots.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import (
    BagChannel,
    BagMessage,
    BagReader,
    BagWriter,
    OfferedQos,
    RecordBatch,
)
from tract_estimator.bag.mcap_format import (
    message_channel_id,
    message_data_span,
    message_log_time,
)
from tract_estimator.bag.output import OutputSet, check_output
from tract_estimator.compiled import register_pickling
from tract_estimator.config.inputs import InputsConfig
from tract_estimator.core.params import TractionParams
from tract_estimator.messages.cdr import LayoutCodec, Value, codec
from tract_estimator.messages.layouts import LAYOUTS, header_stamp_ns, message_values
from tract_estimator.messages.outputs import OUTPUTS, OutputEncoder
from tract_estimator.messages.topics import TRUTH_TOPICS, topic_name
from tract_estimator.replay.conversions import (
    InputMessage,
    fixed_layout,
    input_from_codec,
    to_input,
)
from tract_estimator.replay.summary import ReplaySummary, SummaryAccumulator, SummarySettings
from tract_estimator.replay.tables import ReplayLog
from tract_estimator.replay.topic_matching import BagTopics, TopicRemap, find_topics
from tract_estimator.runtime import (
    Estimator,
    EstimatorOutput,
    EstimatorSettings,
    InputName,
)

PROGRESS_EVERY: Final = 2000
"""Messages between progress callbacks."""


@dataclass(frozen=True, slots=True)
class ReplaySettings:
    """How a replay reads its bag and runs the estimator.

    Attributes:
        estimator: Timeouts, plausibility limits and fallback cap, as the node's parameters.
        namespace: Namespace of the inputs to replay; None to accept the only one in the bag.
        summary: What the summary counts as wheelspin and as a friction drop.
        inputs: The inputs' topics, types and conversions (``inputs.*``).
        remaps: ``FROM:=TO`` rules: the bag's topic FROM plays as TO.
    """

    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)
    namespace: str | None = None
    summary: SummarySettings = field(default_factory=SummarySettings)
    inputs: InputsConfig = field(default_factory=InputsConfig)
    remaps: tuple[TopicRemap, ...] = ()


_DEFAULT_SETTINGS: Final = ReplaySettings()
"""The settings of a replay that names none (frozen: one instance serves every replay)."""


def feed(estimator: Estimator, message: InputMessage) -> EstimatorOutput | None:
    """Give one input to the estimator as the node's callback would; the output for wheel speeds.

    Torque and gear samples return None; a wheel-speed sample (or a rejected wheel-speed
    message) returns its output.
    """
    return estimator.on_input(message.sample)


def estimate_stream(estimator: Estimator, messages: Iterable[InputMessage],
                    ) -> Iterator[tuple[InputMessage, EstimatorOutput]]:
    """The outputs of a stream of inputs: one ``(wheel-speed message, output)`` per wheel speeds.

    This is the whole offline estimator path; a live comparison can run the same stream.
    """
    for message in messages:
        output = feed(estimator, message)
        if output is not None:
            yield message, output


class BagCopier:
    """Copies a bag's messages into a writer, in log-time order, as a replay reads them.

    Messages on the ``replaced`` topics (outputs a live node once recorded) are left out: the
    replay writes its own. The channels are added to the writer on construction, so that the
    output bag lists them before the replay's output topics.
    """

    def __init__(self, reader: BagReader, writer: BagWriter, replaced: set[str]) -> None:
        """Add every channel of ``reader`` not on a ``replaced`` topic to ``writer``."""
        self._reader, self._writer, self._replaced = reader, writer, replaced
        self._channels = {channel.key: writer.add_channel(channel) for channel in reader.channels
                          if channel.topic not in replaced}
        self.copied = 0
        """Messages copied so far."""
        self.interrupted = False
        """Whether ``should_stop`` ended :meth:`messages` early."""

    def messages(self, *, progress: Callable[[float], None] | None = None,
                 should_stop: Callable[[], bool] | None = None) -> Iterator[BagMessage]:
        """Each message, once it is copied; stops early when ``should_stop`` returns True."""
        total = self._reader.message_count or 0
        writer = self._writer
        # The writer's channel id per channel of each file of the bag (-1: a replaced topic).
        targets: dict[int, dict[int, int]] = {}
        index = 0
        for batch in self._reader.record_batches():
            records = batch.records
            file_targets = targets.get(batch.file)
            if file_targets is None:
                file_targets = targets[batch.file] = {}
            for position in batch.positions:
                if should_stop is not None and should_stop():
                    self.interrupted = True
                    return
                if progress is not None and total and index % PROGRESS_EVERY == 0:
                    progress(index / total)
                index += 1
                channel_id = message_channel_id(records, position)
                target = file_targets.get(channel_id)
                if target is None:
                    target = file_targets[channel_id] = self.target(batch.channel(channel_id))
                if target < 0:
                    continue
                writer.copy_record(target, records, position)
                self.copied += 1
                yield batch.message(position)

    def target(self, channel: BagChannel) -> int:
        """The writer's id of ``channel`` (added now if it is new), -1 for a replaced topic."""
        if channel.topic in self._replaced:
            return -1
        channel_id = self._channels.get(channel.key)
        if channel_id is None:
            channel_id = self._channels[channel.key] = self._writer.add_channel(channel)
        return channel_id


def replay_offline(bag_path: str | os.PathLike[str], params: TractionParams,
                   out_path: str | os.PathLike[str] | None, *,
                   settings: ReplaySettings | None = None,
                   log: ReplayLog | None = None,
                   progress: Callable[[float], None] | None = None,
                   should_stop: Callable[[], bool] | None = None,
                   output_set: OutputSet | None = None) -> ReplaySummary:
    """Replay ``bag_path`` through the estimator and write inputs plus outputs to ``out_path``.

    Args:
        bag_path: An MCAP file or rosbag2 directory with the three inputs.
        params: Vehicle parameters the estimator believes (the node's parameter file).
        out_path: The MCAP file to write; its parent directories are created. It must not be
            a file of the input bag, nor lie in an input bag directory. None to write no bag:
            the same replay and summary (``output`` ''), without encoding and writing the
            messages (what ``tract fleet`` does without ``--out-dir``).
        settings: Estimator settings and namespace choice.
        log: Filled with every input, output and truth sample (for CSV and plots) if given.
        progress: Called with the fraction of messages done, now and then.
        should_stop: Polled before each message; when it returns True the replay stops, the
            output is finished and renamed into place, and the summary says ``interrupted``.
        output_set: Stage ``out_path`` in this set (renamed into place when the caller commits
            it, with the run's other outputs) instead of renaming it when the replay ends.

    Returns:
        The summary of the run.

    Raises:
        BagError: The bag is missing, not MCAP, lacks the inputs, or a message does not decode.
            ``out_path`` appears only when the replay completes (or is stopped by
            ``should_stop``): after an error, or an exception such as KeyboardInterrupt, there
            is none, and an existing file of that name is left untouched.
        OutputError: ``out_path`` is (or lies in) the input, or cannot be written.
    """
    settings = settings or _DEFAULT_SETTINGS
    bag = Path(bag_path)
    out = None if out_path is None else Path(out_path)
    if out is not None:
        check_output(out, inputs=(bag,))
    with BagReader(bag) as reader:
        topics = find_topics(reader.channels, source=str(bag), namespace=settings.namespace,
                             inputs=settings.inputs, remaps=settings.remaps)
        summary = SummaryAccumulator.for_params(
            params, compare_truth='truth/wheel_loads' in topics.truth, settings=settings.summary)
        if out is None:
            interrupted = _replay_messages(reader, None, bag, topics, params, settings,
                                           summary, log, progress, should_stop)
        else:
            with BagWriter(out, inputs=(bag,), output_set=output_set) as writer:
                interrupted = _replay_messages(reader, writer, bag, topics, params,
                                               settings, summary, log, progress, should_stop)
        if progress is not None and not interrupted:
            progress(1.0)
    return summary.summary(bag=str(bag), output='' if out is None else str(out),
                           namespace=topics.namespace, interrupted=interrupted)


def _replay_messages(reader: BagReader, writer: BagWriter | None, bag: Path,
                     topics: BagTopics, params: TractionParams, settings: ReplaySettings,
                     summary: SummaryAccumulator, log: ReplayLog | None,
                     progress: Callable[[float], None] | None,
                     should_stop: Callable[[], bool] | None) -> bool:
    """The replay loop of :func:`replay_offline`; whether ``should_stop`` ended it early.

    With a ``writer``, every message not on an output topic is copied into it and the outputs
    are encoded and written; without one, the same messages are counted as copied and nothing
    is encoded: the summary is the same.
    """
    inputs = {topic: InputName(relative) for relative, topic in topics.inputs.items()}
    truth = TruthReader(reader, topics.truth, source=bag)
    outputs = {output.topic: topic_name(topics.namespace, output.topic) for output in OUTPUTS}
    replaced = set(outputs.values())
    layouts = {channel.key: fixed_layout(channel) for channel in reader.channels}
    estimator = Estimator(params, settings.estimator)
    adapters = settings.inputs.adapters
    copier: BagCopier | None = None
    encoded_ids: tuple[int, ...] = ()
    if writer is not None:
        copier = BagCopier(reader, writer, replaced)
        output_ids = {relative: writer.add_topic(topic, OUTPUTS_TYPES[relative],
                                                 qos=OfferedQos.RELIABLE)
                      for relative, topic in outputs.items()}
        encoded_ids = tuple(output_ids[output.topic] for output in OUTPUTS)
    encoder = OutputEncoder(OUTPUTS)
    total = reader.message_count or 0
    index = 0
    copied = 0
    interrupted = False
    # Per channel id of each file of the bag, what to do with its messages.
    routes: dict[int, dict[int, _Route]] = {}
    for batch in reader.record_batches():
        records = batch.records
        file_routes = routes.get(batch.file)
        if file_routes is None:
            file_routes = routes[batch.file] = {}
        for position in batch.positions:
            if should_stop is not None and should_stop():
                interrupted = True
                break
            if progress is not None and total and index % PROGRESS_EVERY == 0:
                progress(index / total)
            index += 1
            channel_id = message_channel_id(records, position)
            route = file_routes.get(channel_id)
            if route is None:
                channel = batch.channel(channel_id)
                layout = layouts.get(channel.key)
                if copier is not None:
                    target = copier.target(channel)
                else:
                    target = -1 if channel.topic in replaced else 0
                route = file_routes[channel_id] = _Route(
                    target, inputs.get(channel.topic),
                    None if layout is None else codec(layout), truth.relative.get(channel.topic))
            target, name, layout_codec, truth_name = (route.target, route.name, route.codec,
                                                      route.truth)
            if target < 0:
                continue
            if writer is not None:
                writer.copy_record(target, records, position)
            copied += 1
            if name is not None:
                log_time = message_log_time(records, position)
                data_start, data_end = message_data_span(records, position)
                decoded = None if layout_codec is None else input_from_codec(
                    name, layout_codec, records, log_time, start=data_start, end=data_end)
                if decoded is None:
                    message = batch.message(position)
                    decoded = to_input(name, reader.decode(message), log_time,
                                       topic=message.channel.topic, adapters=adapters)
                summary.add_input(decoded)
                if log is not None:
                    log.add_input(decoded)
                output = feed(estimator, decoded)
                if output is None:
                    continue
                record = output.record
                if writer is not None:
                    writer.write_messages(encoded_ids, log_time,
                                          encoder.encode(record, decoded.frame_id))
                summary.add_output(record)
                if log is not None:
                    log.add_output(log_time, record)
            elif truth_name is not None:
                truth.take_record(truth_name, batch, position, layout_codec, summary, log)
        if interrupted:
            break
    summary.copied_messages = copied
    return interrupted


class _Route:
    """What a replay does with the messages of one channel of one file of the bag.

    Attributes:
        target: The writer's id of the channel's copy; -1 for a replaced topic (an output),
            0 for any other without a writer.
        name: The input the channel carries, None if none.
        codec: The codec of the channel's fixed layout, None if its schema is not ours.
        truth: The relative truth topic the channel carries, None if none.
    """

    __slots__ = ('codec', 'name', 'target', 'truth')

    def __init__(self, target: int, name: InputName | None, codec: LayoutCodec | None,
                 truth: str | None) -> None:
        self.target = target
        self.name = name
        self.codec = codec
        self.truth = truth


class TruthReader:
    """Decodes the truth topics of a bag and hands their samples to a summary and a log.

    Every truth message is decoded (so that a bad one is an error), straight from CDR when its
    schema is ours. ``truth/wheel_loads`` goes into the summary's load comparison; every
    truth topic goes into the log's tables.

    Args:
        reader: The bag.
        topics: Relative truth name -> absolute topic, those present.
        source: The bag's path, for error messages.
    """

    def __init__(self, reader: BagReader, topics: dict[str, str], *, source: Path) -> None:
        """Remember which topics hold which truth."""
        self._reader, self._source = reader, source
        self.relative = {topic: relative for relative, topic in topics.items()}
        """Absolute topic -> relative truth name."""

    def take(self, message: BagMessage, summary: SummaryAccumulator,
             log: ReplayLog | None) -> None:
        """Decode one truth message (the reader's general decoder) and record it.

        The offline replay reads its records in place instead (:meth:`take_record`).
        """
        relative = self.relative[message.channel.topic]
        stamp, values = self._decode(message, relative)
        self._add(relative, message.log_time_ns, stamp, values, summary, log, fixed=False)

    def take_record(self, relative: str, batch: RecordBatch, position: int,
                    layout_codec: LayoutCodec | None, summary: SummaryAccumulator,
                    log: ReplayLog | None) -> None:
        """:meth:`take` of the message at ``position`` of ``batch``, on truth ``relative``."""
        records = batch.records
        log_time = message_log_time(records, position)
        if layout_codec is not None:
            data_start, data_end = message_data_span(records, position)
            # Only the loads (and a log) take the values; any other truth is only checked.
            stamp_ns, _, values = layout_codec.decoded(
                records, values=log is not None or relative == 'truth/wheel_loads',
                start=data_start, end=data_end)
            if stamp_ns >= 0:
                self._add(relative, log_time, stamp_ns or log_time, values, summary, log,
                          fixed=True)
                return
        stamp, values = self._decode(batch.message(position), relative)
        self._add(relative, log_time, stamp, values, summary, log, fixed=False)

    @staticmethod
    def _add(relative: str, log_time_ns: int, stamp_ns: int, values: tuple[Value, ...],
             summary: SummaryAccumulator, log: ReplayLog | None, *, fixed: bool) -> None:
        """Record decoded truth; ``fixed``: decoded from our layout (its loads are floats)."""
        if relative == 'truth/wheel_loads':
            summary.add_truth_loads(stamp_ns, values if fixed else (
                float(values[0]), float(values[1]), float(values[2]), float(values[3])))
        if log is not None:
            log.add_truth(relative, log_time_ns, stamp_ns, values)

    def _decode(self, message: BagMessage, relative: str) -> tuple[int, tuple[Value, ...]]:
        """Decode a truth message with its schema (``mcap_ros2``)."""
        channel: BagChannel = message.channel
        try:
            decoded_message = self._reader.decode(message)
            values = message_values(LAYOUTS[TRUTH_TOPICS[relative]], decoded_message)
            stamp = header_stamp_ns(decoded_message) or message.log_time_ns
        except (AttributeError, TypeError, ValueError) as err:
            raise BagError(f'{self._source}: truth topic {channel.topic} does not have the '
                           f'fields of its type: {err}') from err
        return stamp, values


OUTPUTS_TYPES: Final = {output.topic: output.type_name for output in OUTPUTS}
"""Message type of each output topic."""


register_pickling(globals())
