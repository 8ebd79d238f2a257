"""Offline replay: a recorded bag through the same Estimator as the node, into a new bag.

Messages are taken in log-time order. Each input is converted to its runtime sample and given to
:class:`~tract_estimator.runtime.Estimator` exactly as the node's callbacks do; each wheel-speed
message yields one set of outputs, written on ``wheel_loads``, ``traction_state`` and
``torque_cap`` (under the inputs' namespace) with the wheel-speed message's log time and header
stamp. Every message of the input bag is copied through unchanged (same bytes, schema and
channel metadata), except messages on the output topics, which the new outputs replace.
Nothing depends on the wall clock, so a replay is deterministic.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tract_estimator.core.params import TractionParams
from tract_estimator.io.bags import BagReader, BagWriter, OfferedQos
from tract_estimator.io.errors import BagError
from tract_estimator.io.topics import OUTPUT_TOPICS, topic_name
from tract_estimator.replay.analysis import ReplayLog, ReplaySummary
from tract_estimator.replay.conversions import InputMessage, encode_outputs, to_input
from tract_estimator.replay.topics import find_topics
from tract_estimator.runtime import (
    Estimator,
    EstimatorOutput,
    EstimatorSettings,
    GearSample,
    InputName,
    TorqueSample,
    WheelSpeedSample,
)

PROGRESS_EVERY = 2000
"""Messages between progress callbacks."""


@dataclass(frozen=True, slots=True)
class ReplaySettings:
    """How a replay reads its bag and runs the estimator.

    Attributes:
        estimator: Timeouts, plausibility limits and fallback cap, as the node's parameters.
        namespace: Namespace of the inputs to replay; None to accept the only one in the bag.
    """

    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)
    namespace: str | None = None


def feed(estimator: Estimator, message: InputMessage) -> EstimatorOutput | None:
    """Give one input to the estimator as the node's callback would; the output for wheel speeds.

    Torque and gear samples return None; a wheel-speed sample returns its output.
    """
    sample = message.sample
    if isinstance(sample, TorqueSample):
        estimator.on_engine_torque(sample)
        return None
    if isinstance(sample, GearSample):
        estimator.on_gear(sample)
        return None
    assert isinstance(sample, WheelSpeedSample)  # InputMessage allows no other type
    return estimator.on_wheel_speeds(sample)


def estimate_stream(estimator: Estimator, messages: Iterable[InputMessage],
                    ) -> Iterator[tuple[InputMessage, EstimatorOutput]]:
    """The outputs of a stream of inputs: one ``(wheel-speed message, output)`` per wheel speeds.

    This is the whole offline estimator path; a live comparison can run the same stream.
    """
    for message in messages:
        output = feed(estimator, message)
        if output is not None:
            yield message, output


def replay_offline(bag_path: str | os.PathLike[str], params: TractionParams,
                   out_path: str | os.PathLike[str], *,
                   settings: ReplaySettings | None = None,
                   log: ReplayLog | None = None,
                   progress: Callable[[float], None] | None = None,
                   should_stop: Callable[[], bool] | None = None) -> ReplaySummary:
    """Replay ``bag_path`` through the estimator and write inputs plus outputs to ``out_path``.

    Args:
        bag_path: An MCAP file or rosbag2 directory with the three inputs.
        params: Vehicle parameters the estimator believes (the node's parameter file).
        out_path: The MCAP file to write; its parent directories are created.
        settings: Estimator settings and namespace choice.
        log: Filled with every input, output and truth sample (for CSV and plots) if given.
        progress: Called with the fraction of messages done, now and then.
        should_stop: Polled before each message; when it returns True the replay stops, the
            output is finished, and the summary says ``interrupted``.

    Returns:
        The summary of the run.

    Raises:
        BagError: The bag is missing, not a complete MCAP, lacks the inputs, or a message does
            not decode. Input problems are found before ``out_path`` is created; a problem met
            part way leaves ``out_path`` a valid MCAP of everything before it.
    """
    settings = settings or ReplaySettings()
    bag, out = Path(bag_path), Path(out_path)
    if out.exists() and bag.exists() and out.resolve() == bag.resolve():
        raise BagError(f'{out}: the output would overwrite the input bag')
    log = log if log is not None else ReplayLog()
    with BagReader(bag) as reader:
        topics = find_topics(reader.channels, source=str(bag), namespace=settings.namespace)
        inputs = {topic: InputName(relative) for relative, topic in topics.inputs.items()}
        truth = {topic: relative for relative, topic in topics.truth.items()}
        outputs = {relative: topic_name(topics.namespace, relative) for relative in OUTPUT_TOPICS}
        replaced = set(outputs.values())
        estimator = Estimator(params, settings.estimator)
        total = reader.message_count or 0
        interrupted = False
        out.parent.mkdir(parents=True, exist_ok=True)
        with BagWriter(out) as writer:
            copied = {channel.key: writer.add_channel(channel) for channel in reader.channels
                      if channel.topic not in replaced}
            output_ids = {relative: writer.add_topic(topic, OUTPUT_TOPICS[relative],
                                                     qos=OfferedQos.RELIABLE)
                          for relative, topic in outputs.items()}
            for index, message in enumerate(reader.messages()):
                if should_stop is not None and should_stop():
                    interrupted = True
                    break
                if progress is not None and total and index % PROGRESS_EVERY == 0:
                    progress(index / total)
                channel = message.channel
                if channel.topic in replaced:
                    continue
                channel_id = copied.get(channel.key)
                if channel_id is None:
                    channel_id = copied[channel.key] = writer.add_channel(channel)
                writer.write(channel_id, message.log_time_ns, message.data,
                             publish_time_ns=message.publish_time_ns)
                log.copied_messages += 1
                name = inputs.get(channel.topic)
                if name is not None:
                    decoded = to_input(name, reader.decode(message), message.log_time_ns,
                                       topic=channel.topic)
                    log.add_input(decoded)
                    output = feed(estimator, decoded)
                    if output is None:
                        continue
                    encoded = encode_outputs(output, decoded.frame_id)
                    for relative, data in (('wheel_loads', encoded.wheel_loads),
                                           ('traction_state', encoded.traction_state),
                                           ('torque_cap', encoded.torque_cap)):
                        writer.write(output_ids[relative], message.log_time_ns, data)
                    log.add_output(message.log_time_ns, output)
                elif channel.topic in truth:
                    try:
                        log.add_truth(truth[channel.topic], message.log_time_ns,
                                      reader.decode(message))
                    except (AttributeError, TypeError, ValueError) as err:
                        raise BagError(f'{bag}: truth topic {channel.topic} does not have the '
                                       f'fields of its type: {err}') from err
        if progress is not None and not interrupted:
            progress(1.0)
    return log.summary(bag=str(bag), output=str(out), namespace=topics.namespace,
                       interrupted=interrupted)
