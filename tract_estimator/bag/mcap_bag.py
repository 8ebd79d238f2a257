"""rosbag2-compatible MCAP bags: a writer that always leaves a valid file, and a lenient reader.

Written bags follow what rosbag2's MCAP storage plugin (Jazzy) writes: profile ``ros2``, one
``ros2msg`` schema per type holding the full definition text with its dependencies, ``cdr``
messages, channel metadata ``offered_qos_profiles`` (QoS YAML, version 9 enum names) and
``topic_type_hash`` (RIHS01), uncompressed chunks with message indexes, and a summary with
statistics, so ``mcap``, ``rosbags``, ``ros2 bag`` and Foxglove read them directly, without a
``metadata.yaml``.

The reader accepts any MCAP whose channels carry ``cdr`` messages with ``ros2msg`` schemas:
rosbag2 recordings, and files from other tools such as ``mcap_ros2.writer.Writer`` that write no
channel metadata. A rosbag2 directory (``metadata.yaml`` plus ``*.mcap``) is read as one bag.
"""

from __future__ import annotations

import heapq
import itertools
import os
import struct
from collections.abc import Iterable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Self

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, Message, MessageIndex, Schema
from mcap.stream_reader import breakup_chunk, get_chunk_data_stream
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2.decoder import DecoderFactory

from tract_estimator import __version__
from tract_estimator.bag.errors import BagError
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.errors import MessageDefinitionError

PROFILE = 'ros2'
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'
LIBRARY = f'tract_estimator {__version__}'
"""Header ``library`` of written bags; fixed so that regenerated bags are byte-identical."""

DEFAULT_CHUNK_SIZE = 256 * 1024
"""Uncompressed chunk size [bytes]: small enough that a replay cut short loses little."""

_INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}
"""rmw's RMW_DURATION_INFINITE as rosbag2 serialises it."""

_RECORD_HEAD = struct.Struct('<BQ')
"""MCAP record prefix: opcode, content length [bytes]."""
_MESSAGE_FIXED_SIZE = 22
"""Message record fields before the data: channel id, sequence, log and publish time."""
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
"""A whole Message record up to its data."""
_MESSAGE_FIELDS = struct.Struct('<HIQQ')


class OfferedQos(StrEnum):
    """The publisher QoS a channel records, as rosbag2 sees it through discovery."""

    SENSOR_DATA = 'best_effort'
    """Sensor data (best effort), the inputs of ``docs/interfaces.md``."""
    RELIABLE = 'reliable'
    """Reliable, the estimator's outputs."""


def offered_qos_yaml(qos: OfferedQos) -> str:
    """The ``offered_qos_profiles`` channel metadata rosbag2 Jazzy writes for one publisher.

    Discovery reports neither history nor depth, so rosbag2 records ``unknown`` and 0.
    """
    profile = {
        'history': 'unknown',
        'depth': 0,
        'reliability': qos.value,
        'durability': 'volatile',
        'deadline': dict(_INFINITE_DURATION),
        'lifespan': dict(_INFINITE_DURATION),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(_INFINITE_DURATION),
        'avoid_ros_namespace_conventions': False,
    }
    return yaml.safe_dump([profile], sort_keys=False).rstrip('\n')


@dataclass(frozen=True, slots=True)
class BagChannel:
    """One topic of a bag with its type.

    Attributes:
        topic: Topic name, e.g. ``/wheel_speeds``.
        type_name: Schema name, e.g. ``tract_estimator_msgs/msg/WheelSpeeds`` ('' without one).
        message_encoding: Message encoding, ``cdr`` for ROS 2.
        schema_encoding: Schema encoding, ``ros2msg`` for the definitions decoded here.
        schema_data: The schema (message definition) bytes.
        metadata: Channel metadata (``offered_qos_profiles``, ``topic_type_hash``; may be empty).
    """

    topic: str
    type_name: str
    message_encoding: str
    schema_encoding: str
    schema_data: bytes = field(repr=False)
    metadata: dict[str, str] = field(default_factory=dict, hash=False, compare=False)

    @property
    def key(self) -> tuple[str, str, str, str, bytes]:
        """What identifies the channel across the files of one bag."""
        return (self.topic, self.type_name, self.message_encoding, self.schema_encoding,
                self.schema_data)


@dataclass(frozen=True, slots=True)
class BagMessage:
    """One message as stored: its channel, times [ns] and CDR bytes."""

    channel: BagChannel
    log_time_ns: int
    publish_time_ns: int
    data: bytes = field(repr=False)


class BagWriter:
    """Writes a rosbag2-compatible MCAP file.

    Use as a context manager: the file is finished (indexes, summary, footer) on leaving the
    block, whether by the end of the block, an exception or KeyboardInterrupt, so whatever was
    written before stays a valid, readable MCAP.

    Args:
        path: Output file; its directory must exist.
        chunk_size: Uncompressed chunk size [bytes]. Chunks are not compressed, so the bytes do
            not depend on a compressor version.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 chunk_size: int = DEFAULT_CHUNK_SIZE) -> None:
        """Open ``path`` for writing and write the MCAP header."""
        self.path = Path(path)
        try:
            self._stream: IO[bytes] = self.path.open('wb')
        except OSError as err:
            raise BagError(f'{self.path}: cannot write: {err.strerror}') from err
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.NONE, index_types=IndexType.ALL,
                              enable_crcs=True)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._chunk_size = chunk_size
        # The per-message path of mcap's Writer (a Message record object, a RecordBuilder call
        # per field) dominates long writes; :meth:`write` appends the same record bytes and
        # index entries to the same chunk builder directly (mcap 1.6, pinned).
        self._statistics = self._writer._Writer__statistics  # type: ignore[attr-defined]
        self._chunk_builder = self._writer._Writer__chunk_builder  # type: ignore[attr-defined]
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._channels: dict[tuple[str, str, str, str, bytes], int] = {}
        self._topics: dict[str, int] = {}
        self._finished = False
        self.message_count = 0

    def __enter__(self) -> Self:
        """Return the writer."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Finish the file, also when leaving on an exception."""
        self.finish()

    def _schema_id(self, name: str, encoding: str, data: bytes) -> int:
        key = (name, encoding, data)
        if key not in self._schemas:
            self._schemas[key] = self._writer.register_schema(name=name, encoding=encoding,
                                                              data=data)
        return self._schemas[key]

    def add_topic(self, topic: str, type_name: str, *, qos: OfferedQos) -> int:
        """Add a channel for an installed message type; return its id.

        The schema text and type hash come from the installed interface files.
        """
        try:
            definition = message_definition(type_name)
        except MessageDefinitionError as err:
            raise BagError(f'{self.path}: {err}') from err
        channel = BagChannel(
            topic=topic, type_name=definition.type_name, message_encoding=MESSAGE_ENCODING,
            schema_encoding=SCHEMA_ENCODING, schema_data=definition.text.encode('utf-8'),
            metadata={'offered_qos_profiles': offered_qos_yaml(qos),
                      'topic_type_hash': definition.type_hash})
        return self.add_channel(channel)

    def add_channel(self, channel: BagChannel) -> int:
        """Add a channel as another bag stored it (copy-through); return its id.

        Adding the same channel again returns the existing id. A topic may appear once only.
        """
        if channel.key in self._channels:
            return self._channels[channel.key]
        if channel.topic in self._topics:
            raise BagError(f'{self.path}: topic {channel.topic} already has a channel of '
                           'another type')
        schema_id = 0
        if channel.schema_encoding or channel.schema_data:
            schema_id = self._schema_id(channel.type_name, channel.schema_encoding,
                                        channel.schema_data)
        channel_id = self._writer.register_channel(
            topic=channel.topic, message_encoding=channel.message_encoding,
            schema_id=schema_id, metadata=dict(channel.metadata))
        self._channels[channel.key] = channel_id
        self._topics[channel.topic] = channel_id
        return channel_id

    def write(self, channel_id: int, log_time_ns: int, data: bytes, *,
              publish_time_ns: int | None = None) -> None:
        """Write one message; ``publish_time_ns`` defaults to the log time (as rosbag2 does).

        The bytes, message index and statistics are those of ``mcap.writer.Writer.add_message``
        (sequence 0); ``tests/bag/test_bags.py`` compares the two.
        """
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        statistics = self._statistics
        if statistics.message_count == 0 or log_time_ns < statistics.message_start_time:
            statistics.message_start_time = log_time_ns
        if log_time_ns > statistics.message_end_time:
            statistics.message_end_time = log_time_ns
        statistics.channel_message_counts[channel_id] += 1
        statistics.message_count += 1
        builder = self._chunk_builder
        if builder.num_messages == 0 or log_time_ns < builder.message_start_time:
            builder.message_start_time = log_time_ns
        if log_time_ns > builder.message_end_time:
            builder.message_end_time = log_time_ns
        index = builder.message_indices.get(channel_id)
        if not index:
            index = builder.message_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                       records=[])
        buffer = builder.record_writer._buffer
        index.records.append((log_time_ns, buffer.tell()))
        builder.num_messages += 1
        buffer.write(_MESSAGE_HEAD.pack(Opcode.MESSAGE, _MESSAGE_FIXED_SIZE + len(data),
                                        channel_id, 0, log_time_ns, publish))
        buffer.write(data)
        if buffer.tell() > self._chunk_size:
            self._writer._Writer__maybe_finalize_chunk()  # type: ignore[attr-defined]
        self.message_count += 1

    def finish(self) -> None:
        """Write indexes, summary and footer and close the file; later calls do nothing."""
        if self._finished:
            return
        self._finished = True
        try:
            self._writer.finish()
        finally:
            self._stream.close()


def _bag_files(path: Path) -> list[Path]:
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_file():
        return [path]
    metadata_path = path / 'metadata.yaml'
    names: list[str] = []
    if metadata_path.is_file():
        try:
            document = yaml.safe_load(metadata_path.read_text(encoding='utf-8'))
            info = document['rosbag2_bagfile_information']
            names = [str(name) for name in info.get('relative_file_paths', [])]
        except (yaml.YAMLError, KeyError, TypeError, AttributeError) as err:
            raise BagError(f'{metadata_path}: not a rosbag2 metadata file: {err}') from err
        storage = info.get('storage_identifier', 'mcap')
        if storage != 'mcap':
            raise BagError(f'{path}: storage {storage!r} is not supported, only mcap '
                           '(convert with `ros2 bag convert`)')
    files = [path / name for name in names] if names else sorted(path.glob('*.mcap'))
    if not files:
        raise BagError(f'{path}: a directory without any .mcap file')
    missing = [str(file) for file in files if not file.is_file()]
    if missing:
        raise BagError(f'{path}: metadata.yaml lists missing files: {", ".join(missing)}')
    return files


def _channel(schema: Schema | None, channel: Channel) -> BagChannel:
    return BagChannel(topic=channel.topic, type_name=schema.name if schema else '',
                      message_encoding=channel.message_encoding,
                      schema_encoding=schema.encoding if schema else '',
                      schema_data=bytes(schema.data) if schema else b'',
                      metadata=dict(channel.metadata))


class _File:
    """One MCAP file of a bag, opened and checked."""

    def __init__(self, path: Path, stack: ExitStack) -> None:
        self.path = path
        try:
            self.stream: IO[bytes] = stack.enter_context(path.open('rb'))
        except OSError as err:
            raise BagError(f'{path}: cannot read: {err.strerror}') from err
        try:
            self.reader = SeekingReader(self.stream, validate_crcs=True)
            summary = self.reader.get_summary()
        except (McapError, ValueError, EOFError, OSError, KeyError, struct.error,
                OverflowError) as err:
            raise BagError(
                f'{path}: not a complete MCAP file ({err or type(err).__name__}); if it is a '
                'recording cut short, `mcap recover` can rebuild it') from err
        if summary is None:
            raise BagError(f'{path}: an MCAP file without a summary section (no index); '
                           '`mcap recover` can add one')
        self.channels = {channel_id: _channel(summary.schemas.get(channel.schema_id), channel)
                         for channel_id, channel in summary.channels.items()}
        self.message_count = summary.statistics.message_count if summary.statistics else None

        self._summary = summary

    def messages(self, topics: set[str] | None) -> Iterator[BagMessage]:
        try:
            chunks = self._chunks_in_order(topics)
            if chunks is None:
                yield from self._messages_through_mcap(topics)
                return
            for chunk_index in chunks:
                yield from self._chunk_messages(chunk_index, topics)
        except (McapError, ValueError, EOFError, OSError, KeyError, struct.error,
                OverflowError) as err:
            raise BagError(f'{self.path}: corrupt data after the messages read so far '
                           f'({err or type(err).__name__})') from err

    def _chunks_in_order(self, topics: set[str] | None) -> list[ChunkIndex] | None:
        """The chunks to read, when reading them one after the other gives log-time order.

        That is when no two chunks overlap in log time (a shared boundary time is fine if the
        earlier chunk also comes first in the file: mcap breaks ties by file position), as in
        every bag written in time order. Otherwise None: mcap's reader merges the messages.
        Chunks mcap would skip for ``topics`` (by their message indexes) are skipped too.
        """
        summary = self._summary
        if not summary.chunk_indexes:
            return None
        chunks = sorted(summary.chunk_indexes,
                        key=lambda index: (index.message_start_time, index.chunk_start_offset))
        for earlier, later in itertools.pairwise(chunks):
            if earlier.message_end_time > later.message_start_time or (
                    earlier.message_end_time == later.message_start_time
                    and earlier.chunk_start_offset > later.chunk_start_offset):
                return None
        if topics is None:
            return chunks
        return [index for index in chunks if not index.message_index_offsets or any(
            summary.channels[channel_id].topic in topics
            for channel_id in index.message_index_offsets)]

    def _chunk_messages(self, chunk_index: ChunkIndex,
                        topics: set[str] | None) -> list[BagMessage]:
        """One chunk's messages in log-time order (file order among equal times), as mcap.

        The whole chunk is read and checked (CRC) before any of its messages is returned, as
        mcap's reader does; records are parsed with precompiled structs.
        """
        self.stream.seek(chunk_index.chunk_start_offset + _RECORD_HEAD.size)
        chunk = Chunk.read(ReadDataStream(self.stream))
        stream, size = get_chunk_data_stream(chunk, validate_crc=True)
        data = stream.read(size)
        channels = self.channels
        messages: list[BagMessage] = []
        position, end = 0, len(data)
        while position < end:
            opcode, length = _RECORD_HEAD.unpack_from(data, position)
            position += _RECORD_HEAD.size
            if opcode == Opcode.MESSAGE:
                if length < _MESSAGE_FIXED_SIZE or position + length > end:
                    return self._records_through_mcap(chunk, topics)
                channel_id, _, log_time, publish_time = _MESSAGE_FIELDS.unpack_from(
                    data, position)
                channel = channels[channel_id]  # KeyError (corrupt) as mcap's reader
                if topics is None or channel.topic in topics:
                    messages.append(BagMessage(
                        channel=channel, log_time_ns=log_time, publish_time_ns=publish_time,
                        data=data[position + _MESSAGE_FIXED_SIZE:position + length]))
            position += length
        if any(earlier.log_time_ns > later.log_time_ns
               for earlier, later in itertools.pairwise(messages)):
            messages.sort(key=lambda message: message.log_time_ns)
        return messages

    def _records_through_mcap(self, chunk: Chunk, topics: set[str] | None) -> list[BagMessage]:
        """A chunk with an odd record (too short, or past the end) read as mcap reads it."""
        messages = [BagMessage(channel=self.channels[record.channel_id],
                               log_time_ns=record.log_time, publish_time_ns=record.publish_time,
                               data=bytes(record.data))
                    for record in breakup_chunk(chunk, validate_crc=True)
                    if isinstance(record, Message)]
        messages = [message for message in messages
                    if topics is None or message.channel.topic in topics]
        messages.sort(key=lambda message: message.log_time_ns)
        return messages

    def _messages_through_mcap(self, topics: set[str] | None) -> Iterator[BagMessage]:
        for schema, channel, message in self.reader.iter_messages(
                topics=sorted(topics) if topics is not None else None, log_time_order=True):
            bag_channel = self.channels.get(channel.id) or _channel(schema, channel)
            yield BagMessage(channel=bag_channel, log_time_ns=message.log_time,
                             publish_time_ns=message.publish_time, data=bytes(message.data))


class BagReader:
    """Reads the messages of an MCAP bag (a file, or a rosbag2 directory of them).

    Use as a context manager. Messages come in log-time order across all files.

    Args:
        path: An ``.mcap`` file or a rosbag2 bag directory.

    Raises:
        BagError: The path is missing, or a file is not a complete MCAP.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        """Open every file of the bag and read its summary."""
        self.path = Path(path)
        self._stack = ExitStack()
        try:
            self._files = [_File(file, self._stack) for file in _bag_files(self.path)]
        except BaseException:
            self._stack.close()
            raise
        self._decoders: dict[tuple[str, str, bytes], Any] = {}
        self._factory = DecoderFactory()

    def __enter__(self) -> Self:
        """Return the reader."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Close the files."""
        self.close()

    def close(self) -> None:
        """Close the files."""
        self._stack.close()

    @property
    def channels(self) -> list[BagChannel]:
        """Every channel listed in the files' summaries, in file and id order, deduplicated."""
        seen: dict[tuple[str, str, str, str, bytes], BagChannel] = {}
        for file in self._files:
            for channel_id in sorted(file.channels):
                channel = file.channels[channel_id]
                seen.setdefault(channel.key, channel)
        return list(seen.values())

    @property
    def message_count(self) -> int | None:
        """Number of messages from the summaries' statistics; None when a file has none."""
        total = 0
        for file in self._files:
            if file.message_count is None:
                return None
            total += file.message_count
        return total

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """The messages (of ``topics`` only, when given) in log-time order.

        Raises:
            BagError: A file turns out corrupt while reading it.
        """
        wanted = set(topics) if topics is not None else None
        streams = [file.messages(wanted) for file in self._files]
        if len(streams) == 1:
            yield from streams[0]
            return
        yield from heapq.merge(*streams, key=lambda message: message.log_time_ns)

    def decode(self, message: BagMessage) -> Any:
        """Decode a message with its channel's ``ros2msg`` schema (via ``mcap_ros2``).

        Raises:
            BagError: The channel is not CDR with a ``ros2msg`` schema, or the bytes do not
                match the schema.
        """
        channel = message.channel
        key = (channel.type_name, channel.schema_encoding, channel.schema_data)
        decoder = self._decoders.get(key)
        if decoder is None:
            if channel.message_encoding != MESSAGE_ENCODING or (
                    channel.schema_encoding != SCHEMA_ENCODING):
                raise BagError(
                    f'{self.path}: topic {channel.topic} ({channel.type_name or "no schema"}) '
                    f'is {channel.message_encoding!r} with a {channel.schema_encoding!r} '
                    'schema; only cdr messages with ros2msg schemas can be decoded')
            schema = Schema(id=len(self._decoders) + 1, name=channel.type_name,
                            encoding=channel.schema_encoding, data=channel.schema_data)
            try:
                decoder = self._factory.decoder_for(channel.message_encoding, schema)
            except (McapError, ValueError, KeyError, IndexError) as err:
                raise BagError(f'{self.path}: topic {channel.topic}: cannot parse the schema '
                               f'of {channel.type_name}: {err}') from err
            if decoder is None:
                raise BagError(f'{self.path}: topic {channel.topic}: no decoder for '
                               f'{channel.type_name}')
            self._decoders[key] = decoder
        try:
            return decoder(message.data)
        except (McapError, ValueError, KeyError, IndexError, EOFError, AssertionError,
                struct.error) as err:
            raise BagError(f'{self.path}: topic {channel.topic}: message at log time '
                           f'{message.log_time_ns} ns does not decode as {channel.type_name}: '
                           f'{err or type(err).__name__}') from err

