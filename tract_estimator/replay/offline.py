"""Offline replay: a recorded bag through the same Estimator as the node, into a new bag.

Messages are taken in log-time order. Each input is converted to its runtime sample and given to
:class:`~tract_estimator.runtime.Estimator` exactly as the node's callbacks do; each wheel-speed
message yields one set of outputs, written on ``wheel_loads``, ``traction_state`` and
``torque_cap`` (under the inputs' namespace) with the wheel-speed message's log time and header
stamp. Every message of the input bag is copied through unchanged (same bytes, schema and
channel metadata), except messages on the output topics, which the new outputs replace.
Nothing depends on the wall clock, so a replay is deterministic.

Inputs whose schema is our installed definition are read straight from their CDR bytes
(``io.cdr.decode_fixed``); anything else goes through ``mcap_ros2``. Without a caller's
:class:`ReplayLog`, the summary is kept as running totals (:class:`RunningSummary`), so memory
stays flat however long the bag.
"""

from __future__ import annotations

import math
import os
from array import array
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import BagMessage, BagReader, BagWriter, OfferedQos
from tract_estimator.core.loads import WHEEL_NAMES
from tract_estimator.core.params import TractionParams
from tract_estimator.messages.cdr import decode_fixed
from tract_estimator.messages.topics import OUTPUT_TOPICS, topic_name, type_short_name
from tract_estimator.replay.analysis import (
    TRUTH_MATCH_TOLERANCE_NS,
    ReplayLog,
    ReplaySummary,
    WheelLoadError,
)
from tract_estimator.replay.conversions import (
    InputMessage,
    encode_outputs,
    fixed_layout,
    header_stamp_ns,
    input_from_cdr,
    to_input,
    wheel_values,
)
from tract_estimator.replay.topic_matching import find_topics
from tract_estimator.runtime import (
    Estimator,
    EstimatorOutput,
    EstimatorSettings,
    GearSample,
    InputName,
    Status,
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
        channels, writer = self._channels, self._writer
        for index, message in enumerate(self._reader.messages()):
            if should_stop is not None and should_stop():
                self.interrupted = True
                return
            if progress is not None and total and index % PROGRESS_EVERY == 0:
                progress(index / total)
            channel = message.channel
            if channel.topic in self._replaced:
                continue
            channel_id = channels.get(channel.key)
            if channel_id is None:
                channel_id = channels[channel.key] = writer.add_channel(channel)
            writer.write(channel_id, message.log_time_ns, message.data,
                         publish_time_ns=message.publish_time_ns)
            self.copied += 1
            yield message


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
    # Without a caller's log only the summary is needed: keep running totals, not every row.
    with BagReader(bag) as reader:
        topics = find_topics(reader.channels, source=str(bag), namespace=settings.namespace)
        record: ReplayLog | RunningSummary = log if log is not None else RunningSummary(
            compare_truth=bool(topics.truth))
        inputs = {topic: InputName(relative) for relative, topic in topics.inputs.items()}
        truth = {topic: relative for relative, topic in topics.truth.items()}
        outputs = {relative: topic_name(topics.namespace, relative) for relative in OUTPUT_TOPICS}
        replaced = set(outputs.values())
        layouts = {channel.key: fixed_layout(channel, type_short_name(channel.type_name))
                   for channel in reader.channels}
        estimator = Estimator(params, settings.estimator)
        out.parent.mkdir(parents=True, exist_ok=True)
        with BagWriter(out) as writer:
            copier = BagCopier(reader, writer, replaced)
            output_ids = {relative: writer.add_topic(topic, OUTPUT_TOPICS[relative],
                                                     qos=OfferedQos.RELIABLE)
                          for relative, topic in outputs.items()}
            loads_id, state_id, cap_id = (output_ids['wheel_loads'],
                                          output_ids['traction_state'], output_ids['torque_cap'])
            for message in copier.messages(progress=progress, should_stop=should_stop):
                channel = message.channel
                log_time = message.log_time_ns
                record.copied_messages += 1
                name = inputs.get(channel.topic)
                if name is not None:
                    kind = layouts.get(channel.key)
                    decoded = None if kind is None else input_from_cdr(
                        name, kind, message.data, log_time)
                    if decoded is None:
                        decoded = to_input(name, reader.decode(message), log_time,
                                           topic=channel.topic)
                    record.add_input(decoded)
                    output = feed(estimator, decoded)
                    if output is None:
                        continue
                    encoded = encode_outputs(output, decoded.frame_id)
                    writer.write(loads_id, log_time, encoded.wheel_loads)
                    writer.write(state_id, log_time, encoded.traction_state)
                    writer.write(cap_id, log_time, encoded.torque_cap)
                    record.add_output(log_time, output)
                elif channel.topic in truth:
                    _record_truth(record, reader, message, truth[channel.topic],
                                  layouts.get(channel.key), source=bag)
        if progress is not None and not copier.interrupted:
            progress(1.0)
    return record.summary(bag=str(bag), output=str(out), namespace=topics.namespace,
                          interrupted=copier.interrupted)


def _record_truth(record: ReplayLog | RunningSummary, reader: BagReader, message: BagMessage,
                  relative: str, kind: str | None, *, source: Path) -> None:
    """Decode a truth message (every one, so that a bad one is an error) and record it."""
    channel = message.channel
    if isinstance(record, RunningSummary) and kind is not None:
        decoded = decode_fixed(kind, message.data)
        if decoded is not None:
            header, values = decoded
            if relative == 'truth/wheel_loads':
                record.add_truth_loads(header.stamp_ns or message.log_time_ns,
                                       (float(values[0]), float(values[1]),
                                        float(values[2]), float(values[3])))
            return
    try:
        record.add_truth(relative, message.log_time_ns, reader.decode(message))
    except (AttributeError, TypeError, ValueError) as err:
        raise BagError(f'{source}: truth topic {channel.topic} does not have the '
                       f'fields of its type: {err}') from err


class RunningSummary:
    """What :meth:`ReplayLog.summary` computes, kept as running totals while replaying.

    The same numbers, bit for bit (``tests/replay/test_running_summary.py`` compares the two on
    every committed bag), in memory that grows by 4 bytes per output (the stamp gaps, for the
    median period that weights the last output) and, only in bags with truth topics, by the
    stamps and loads of the truth and of the OK outputs (80 bytes per pair) for the
    nearest-stamp comparison; not by whole rows of Python objects.
    """

    def __init__(self, *, compare_truth: bool) -> None:
        """Start with nothing seen; keep OK outputs' loads only to ``compare_truth``."""
        self.copied_messages = 0
        self._compare_truth = compare_truth
        self._inputs = dict.fromkeys(InputName, 0)
        self._first_stamp_ns: int | None = None
        self._first_log_ns: int | None = None
        self._last_log_ns: int | None = None
        self._status_counts = dict.fromkeys(Status, 0)
        self._outputs = 0
        self._previous: tuple[int, bool, bool] | None = None
        """Stamp of the previous output, whether it was OK beyond the limit, cap active."""
        self._gaps_ns = array('i')
        """Stamp gaps [ns]; 32 bits while they fit (4 bytes per output at any usual rate)."""
        self._over_s: float = 0
        self._active_s: float = 0
        self._min_margin: float | None = None
        self._min_margin_stamp_ns = 0
        self._truth_stamps = array('q')
        self._truth_loads = array('d')
        self._ok_stamps = array('q')
        self._ok_loads = array('d')

    def add_input(self, message: InputMessage) -> None:
        """Count an input message."""
        if self._first_stamp_ns is None:
            self._first_stamp_ns = message.sample.stamp_ns
        if self._first_log_ns is None:
            self._first_log_ns = message.log_time_ns
        self._last_log_ns = message.log_time_ns
        self._inputs[message.name] += 1

    def add_output(self, log_time_ns: int, output: EstimatorOutput) -> None:
        """Take one output into the totals."""
        stamp = output.stamp_ns
        if self._previous is not None:
            earlier, over, active = self._previous
            try:
                self._gaps_ns.append(stamp - earlier)
            except OverflowError:  # a gap beyond +-2.1 s: widen to 64 bits, once
                self._gaps_ns = array('q', self._gaps_ns)
                self._gaps_ns.append(stamp - earlier)
            self._weigh((stamp - earlier) * 1e-9, over, active)
        self._outputs += 1
        self._status_counts[output.status] += 1
        margin = output.estimate.margin
        ok = output.status == Status.OK
        if ok:
            if self._min_margin is None or margin < self._min_margin:
                self._min_margin, self._min_margin_stamp_ns = margin, stamp
            if self._compare_truth:
                self._ok_stamps.append(stamp)
                self._ok_loads.extend(output.estimate.loads.as_tuple())
        self._previous = (stamp, ok and margin < 0.0, bool(int(output.cap_active)))

    def _weigh(self, duration_s: float, over: bool, active: bool) -> None:
        if over:
            self._over_s += duration_s
        if active:
            self._active_s += duration_s

    def add_truth_loads(self, stamp_ns: int, loads_n: tuple[float, float, float, float]) -> None:
        """Keep a ``truth/wheel_loads`` sample for the comparison."""
        self._truth_stamps.append(stamp_ns)
        self._truth_loads.extend(loads_n)

    def add_truth(self, relative: str, log_time_ns: int, message: Any) -> None:
        """Take a decoded truth message, reading the fields :meth:`ReplayLog.add_truth` reads."""
        stamp = header_stamp_ns(message) or log_time_ns
        if relative == 'truth/wheel_loads':
            self.add_truth_loads(stamp, wheel_values(message))
        else:
            (float(message.drive_force_n), float(message.traction_limit_n),
             float(message.margin), float(message.speed_mps), float(message.accel_mps2),
             float(message.friction_coefficient),
             *(float(slip) for slip in message.slip_ratio), int(message.status))

    def _load_errors(self) -> tuple[int, tuple[WheelLoadError, ...]]:
        """Nearest truth sample within the tolerance per OK output, as ReplayLog does it."""
        if not self._truth_stamps or not self._ok_stamps:
            return 0, ()
        order = np.argsort(np.frombuffer(self._truth_stamps, dtype=np.int64), kind='stable')
        truth_stamps = np.frombuffer(self._truth_stamps, dtype=np.int64)[order]
        truth_loads = np.frombuffer(self._truth_loads).reshape(-1, 4)[order]
        stamps = np.frombuffer(self._ok_stamps, dtype=np.int64)
        position = np.searchsorted(truth_stamps, stamps, side='left')
        count = truth_stamps.size
        left = np.clip(position - 1, 0, count - 1)
        right = np.clip(position, 0, count - 1)
        left_gap = np.abs(truth_stamps[left] - stamps)
        right_gap = np.abs(truth_stamps[right] - stamps)
        use_left = (position >= 1) & (left_gap <= TRUTH_MATCH_TOLERANCE_NS)
        use_right = (position < count) & (right_gap <= TRUTH_MATCH_TOLERANCE_NS) & (
            ~use_left | (right_gap < left_gap))
        matched = use_left | use_right
        if not matched.any():
            return 0, ()
        best = np.where(use_right, right, left)[matched]
        estimates = np.frombuffer(self._ok_loads).reshape(-1, 4)[matched]
        truths = truth_loads[best]
        errors = []
        pairs = int(matched.sum())
        for wheel_index, wheel in enumerate(WHEEL_NAMES):
            diffs = estimates[:, wheel_index] - truths[:, wheel_index]
            mean_true = math.fsum(truths[:, wheel_index].tolist()) / pairs
            rms = math.sqrt(math.fsum((diffs * diffs).tolist()) / pairs)
            largest = float(np.max(np.abs(diffs)))
            scale = 100.0 / mean_true if mean_true > 0.0 else math.nan
            errors.append(WheelLoadError(wheel=wheel, rms_n=rms, max_n=largest,
                                         rms_pct=rms * scale, max_pct=largest * scale))
        return pairs, tuple(errors)

    def summary(self, *, bag: str, output: str, namespace: str,
                interrupted: bool) -> ReplaySummary:
        """The summary of everything taken in."""
        over, active = self._over_s, self._active_s
        if self._previous is not None:
            last = 0.0
            if self._gaps_ns:
                ordered = np.frombuffer(self._gaps_ns, dtype=np.dtype(
                    f'i{self._gaps_ns.itemsize}'))
                ordered.sort()  # in place: no second copy of the gaps at the peak
                middle = ordered.size // 2
                if ordered.size % 2:
                    last = int(ordered[middle]) * 1e-9
                else:
                    last = (int(ordered[middle - 1]) * 1e-9 + int(ordered[middle]) * 1e-9) / 2
            _, last_over, last_active = self._previous
            if last_over:
                over += last
            if last_active:
                active += last
        min_time = None
        if self._min_margin is not None:
            min_time = (self._min_margin_stamp_ns - (self._first_stamp_ns or 0)) * 1e-9
        compared, load_errors = self._load_errors()
        span = 0.0
        if self._first_log_ns is not None and self._last_log_ns is not None:
            span = (self._last_log_ns - self._first_log_ns) * 1e-9
        return ReplaySummary(
            bag=bag, output=output, namespace=namespace, duration_s=span,
            input_messages={name.value: count for name, count in self._inputs.items()},
            copied_messages=self.copied_messages, outputs=self._outputs,
            status_counts={member.name.lower(): count
                           for member, count in self._status_counts.items()},
            min_margin=self._min_margin, min_margin_time_s=min_time, time_over_limit_s=over,
            cap_active_s=active, truth_compared=compared, load_errors=load_errors,
            interrupted=interrupted)
