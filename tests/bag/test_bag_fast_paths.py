"""BagWriter and BagReader are our own MCAP code: the bytes and the order of mcap's, checked."""

from __future__ import annotations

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
