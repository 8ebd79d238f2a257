"""BagWriter and BagReader are our own MCAP code: the bytes and the order of mcap's, checked."""

from __future__ import annotations

import heapq
import random
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from tract_estimator.bag.mcap_bag import (
    LIBRARY,
    MESSAGE_ENCODING,
    PROFILE,
    SCHEMA_ENCODING,
    BagReader,
    BagWriter,
    OfferedQos,
    offered_qos_yaml,
)
from tract_estimator.bag.mcap_format import (
    McapFormatError,
    message_channel_id,
    message_data,
    message_log_time,
)
from tract_estimator.messages.cdr import encode_wheel_quad
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.topics import INPUT_TOPICS


class _McapReference:
    """The same calls as BagWriter, written by mcap's own ``Writer`` (the reference)."""

    def __init__(self, path: Path, *, chunk_size: int) -> None:
        self._stream = path.open('wb')
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.NONE, index_types=IndexType.ALL,
                              enable_crcs=True)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}

    def add_topic(self, topic: str, type_name: str, *, qos: OfferedQos) -> int:
        definition = message_definition(type_name)
        if definition.type_name not in self._schemas:
            self._schemas[definition.type_name] = self._writer.register_schema(
                name=definition.type_name, encoding=SCHEMA_ENCODING,
                data=definition.text.encode())
        return self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING,
            schema_id=self._schemas[definition.type_name],
            metadata={'offered_qos_profiles': offered_qos_yaml(qos),
                      'topic_type_hash': definition.type_hash})

    def write(self, channel_id: int, log_time_ns: int, data: bytes, *,
              publish_time_ns: int | None = None) -> None:
        self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None
                                 else publish_time_ns)

    def finish(self) -> None:
        self._writer.finish()
        self._stream.close()


def _write(writer: BagWriter | _McapReference, *, seed: int, count: int, shuffle: int) -> None:
    rng = random.Random(seed)
    ids = [writer.add_topic(f'/{name}', type_name, qos=OfferedQos.SENSOR_DATA)
           for name, type_name in INPUT_TOPICS.items()]
    for index in range(count):
        log_time = 1_000_000 * index + rng.randrange(shuffle) * 1_000_000
        data = encode_wheel_quad(log_time, 'f' * rng.randrange(5), (rng.random(),) * 4)
        publish = None if index % 3 else log_time + 5
        writer.write(rng.choice(ids), log_time, data, publish_time_ns=publish)


@pytest.mark.parametrize(('chunk_size', 'shuffle'), [(1024, 1), (1024, 400), (1 << 20, 50)])
def test_write_matches_mcap_add_message(tmp_path: Path, chunk_size: int, shuffle: int) -> None:
    """Same file, byte for byte, as mcap's Writer: in order, shuffled, one chunk or many."""
    with BagWriter(tmp_path / 'fast.mcap', chunk_size=chunk_size) as fast:
        _write(fast, seed=3, count=3000, shuffle=shuffle)
    reference = _McapReference(tmp_path / 'mcap.mcap', chunk_size=chunk_size)
    _write(reference, seed=3, count=3000, shuffle=shuffle)
    reference.finish()
    assert (tmp_path / 'fast.mcap').read_bytes() == (tmp_path / 'mcap.mcap').read_bytes()


@pytest.mark.parametrize('shuffle', [1, 3, 400])
@pytest.mark.parametrize('topics', [None, {'/gear'}])
def test_messages_in_mcap_log_time_order(tmp_path: Path, shuffle: int,
                                         topics: set[str] | None) -> None:
    """Messages, times and bytes come in mcap's log-time order, overlapping chunks or not."""
    path = tmp_path / 'bag.mcap'
    with BagWriter(path, chunk_size=2048) as writer:
        _write(writer, seed=5, count=2000, shuffle=shuffle)
    with path.open('rb') as stream:
        expected = [(channel.topic, message.log_time, message.publish_time, message.data)
                    for _, channel, message in make_reader(stream).iter_messages(
                        topics=sorted(topics) if topics else None, log_time_order=True)]
    with BagReader(path) as reader:
        got = [(message.channel.topic, message.log_time_ns, message.publish_time_ns,
                message.data) for message in reader.messages(topics)]
    assert got == expected


@pytest.mark.parametrize('files', [1, 3])
@pytest.mark.parametrize('topics', [None, {'/gear'}])
def test_message_batches_are_the_messages_in_order(tmp_path: Path, files: int,
                                                   topics: set[str] | None) -> None:
    """message_batches, joined, is messages(): one file read chunk by chunk, or files merged."""
    bag = tmp_path / 'bag'
    bag.mkdir()
    for number in range(files):
        with BagWriter(bag / f'part_{number}.mcap', chunk_size=2048) as writer:
            _write(writer, seed=7 + number, count=1500, shuffle=3)
    path = bag / 'part_0.mcap' if files == 1 else bag
    with BagReader(path) as reader:
        expected = [(message.channel.topic, message.log_time_ns, message.data)
                    for message in reader.messages(topics)]
        batches = list(reader.message_batches(topics))
    assert len(batches) > 1
    assert [(message.channel.topic, message.log_time_ns, message.data)
            for batch in batches for message in batch] == expected


def _source_bag(path: Path, *, seed: int, count: int, shuffle: int) -> None:
    """Messages on four channels, shuffled in time, a third with a sequence number."""
    rng = random.Random(seed)
    with BagWriter(path, chunk_size=2048) as writer:
        ids = [writer.add_topic(f'/{name}', type_name, qos=OfferedQos.SENSOR_DATA)
               for name, type_name in INPUT_TOPICS.items()]
        ids.append(writer.add_topic('/other', INPUT_TOPICS['gear'], qos=OfferedQos.RELIABLE))
        for index in range(count):
            log_time = 1_000_000 * index + rng.randrange(shuffle) * 1_000_000
            data = encode_wheel_quad(log_time, 'f' * rng.randrange(5), (rng.random(),) * 4)
            writer.write(rng.choice(ids), log_time, data,
                         publish_time_ns=None if index % 2 else log_time + 7,
                         sequence=0 if index % 3 else index)


@pytest.mark.parametrize('shuffle', [1, 400])
@pytest.mark.parametrize('chunk_size', [700, 1 << 20])
def test_copy_record_writes_what_write_writes(tmp_path: Path, shuffle: int,
                                              chunk_size: int) -> None:
    """copy_record of each record read gives the bytes of write() of its data and times.

    Records on their own channel id with sequence 0 are copied as they are; those on another
    id, or with a sequence number, get a new head: both as write() with sequence 0.
    """
    _source_bag(tmp_path / 'source.mcap', seed=11, count=1500, shuffle=shuffle)
    with (BagReader(tmp_path / 'source.mcap') as reader,
          BagWriter(tmp_path / 'copied.mcap', chunk_size=chunk_size) as copied,
          BagWriter(tmp_path / 'written.mcap', chunk_size=chunk_size) as written):
        # The second and third channels swap their ids, the others keep theirs.
        first, second, third, fourth = reader.channels
        channels = [first, third, second, fourth]
        ids = [(copied.add_channel(channel), written.add_channel(channel))
               for channel in channels]
        targets = {channel.topic: id_pair for channel, id_pair in zip(channels, ids,
                                                                      strict=True)}
        for batch in reader.record_batches():
            for position in batch.positions:
                message = batch.message(position)
                copied_id, written_id = targets[message.channel.topic]
                copied.copy_record(copied_id, batch.records, position)
                written.write(written_id, message.log_time_ns, message.data,
                              publish_time_ns=message.publish_time_ns)
    assert (tmp_path / 'copied.mcap').read_bytes() == (tmp_path / 'written.mcap').read_bytes()


def test_copy_record_refuses_what_is_not_a_whole_message(tmp_path: Path) -> None:
    """A position that is not the start of a whole Message record is refused, not copied."""
    _source_bag(tmp_path / 'source.mcap', seed=2, count=20, shuffle=1)
    with BagReader(tmp_path / 'source.mcap') as reader:
        batch = next(iter(reader.record_batches()))
    with BagWriter(tmp_path / 'out.mcap') as writer:
        channel_id = writer.add_channel(reader.channels[0])
        for position in (-1, 1, len(batch.records), len(batch.records) - 20):
            with pytest.raises(McapFormatError):
                writer.copy_record(channel_id, batch.records, position)
        cut = batch.records[:batch.positions[-1] + 40]
        with pytest.raises(McapFormatError, match='does not fit'):
            writer.copy_record(channel_id, cut, batch.positions[-1])
        assert writer.message_count == 0


@pytest.mark.parametrize('chunk_size', [300, 1 << 20])
def test_write_messages_writes_what_write_writes(tmp_path: Path, chunk_size: int) -> None:
    """write_messages of a set of messages of one log time is write() of each in turn."""
    rng = random.Random(4)
    with (BagWriter(tmp_path / 'batched.mcap', chunk_size=chunk_size) as batched,
          BagWriter(tmp_path / 'single.mcap', chunk_size=chunk_size) as single):
        ids = [(batched.add_topic(f'/{name}', type_name, qos=OfferedQos.RELIABLE),
                single.add_topic(f'/{name}', type_name, qos=OfferedQos.RELIABLE))
               for name, type_name in INPUT_TOPICS.items()]
        for index in range(400):
            log_time = 1_000_000 * index + rng.randrange(3) * 1_000_000
            chosen = rng.sample(ids, rng.randrange(len(ids) + 1))
            messages = [encode_wheel_quad(log_time, 'f' * rng.randrange(9), (rng.random(),) * 4)
                        for _ in chosen]
            batched.write_messages(tuple(pair[0] for pair in chosen), log_time, messages)
            for (_, single_id), data in zip(chosen, messages, strict=True):
                single.write(single_id, log_time, data)
    assert (tmp_path / 'batched.mcap').read_bytes() == (tmp_path / 'single.mcap').read_bytes()


@pytest.mark.parametrize('files', [1, 3])
@pytest.mark.parametrize('topics', [None, {'/gear', '/other'}])
def test_record_batches_hold_the_messages_in_log_time_order(tmp_path: Path, files: int,
                                                            topics: set[str] | None) -> None:
    """record_batches give each file's messages in mcap's order, files merged by log time.

    Ties across files: the earlier file first; each batch holds records of one file.
    """
    bag = tmp_path / 'bag'
    bag.mkdir()
    streams = []
    for number in range(files):
        path = bag / f'part_{number}.mcap'
        _source_bag(path, seed=20 + number, count=700, shuffle=3)
        with path.open('rb') as stream:
            streams.append([(message.log_time, channel.topic, message.publish_time,
                             message.data)
                            for _, channel, message in make_reader(stream).iter_messages(
                                topics=sorted(topics) if topics else None,
                                log_time_order=True)])
    expected = list(heapq.merge(*streams, key=lambda item: item[0]))
    with BagReader(bag / 'part_0.mcap' if files == 1 else bag) as reader:
        got = []
        for batch in reader.record_batches(topics):
            for position in batch.positions:
                message = batch.message(position)
                assert batch.channel(message_channel_id(batch.records, position)) is (
                    message.channel)
                got.append((message_log_time(batch.records, position), message.channel.topic,
                            message.publish_time_ns, message_data(batch.records, position)))
    assert got == expected
