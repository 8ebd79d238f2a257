"""rosbag2-compatible MCAP bags: a writer that leaves a whole file or none, and a lenient reader.

Written bags follow what rosbag2's MCAP storage plugin (Jazzy) writes: profile ``ros2``, one
``ros2msg`` schema per type holding the full definition text with its dependencies, ``cdr``
messages, channel metadata ``offered_qos_profiles`` (QoS YAML, version 9 enum names) and
``topic_type_hash`` (RIHS01), uncompressed chunks with message indexes, and a summary with
statistics, so ``mcap``, ``rosbags``, ``ros2 bag`` and Foxglove read them directly, without a
``metadata.yaml``. The MCAP records are our own (:mod:`tract_estimator.bag.mcap_writer`), byte
for byte what ``mcap.writer.Writer`` writes; the file appears under its name only when complete
(:mod:`tract_estimator.bag.output`).

The reader accepts any MCAP whose channels carry ``cdr`` messages with ``ros2msg`` schemas:
rosbag2 recordings, and files from other tools such as ``mcap_ros2.writer.Writer`` that write no
channel metadata, with chunks uncompressed or compressed with zstd or lz4. A file without a
summary (a recording cut short) is read by a linear scan, with a warning on the
``tract_estimator.bag`` logger. A rosbag2 directory (``metadata.yaml`` plus ``*.mcap``) is read
as one bag.
"""

from __future__ import annotations

import functools
import heapq
import io
import logging
import os
from collections.abc import Iterable, Iterator
from contextlib import ExitStack, redirect_stderr, suppress
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Final, Self

import yaml
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from tract_estimator import __version__
from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_format import (
    ChannelRecord,
    McapFormatError,
    NotMcapError,
    SchemaRecord,
    message_channel_id,
    message_data,
    message_log_time,
    message_publish_time,
)
from tract_estimator.bag.mcap_reader import McapFile
from tract_estimator.bag.mcap_writer import McapWriter
from tract_estimator.bag.output import AtomicOutput, OutputSet
from tract_estimator.compiled import register_pickling
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.errors import MessageDefinitionError

LOGGER = logging.getLogger('tract_estimator.bag')
"""Warnings about bags read in a degraded way (no summary: a linear scan)."""

PROFILE = 'ros2'
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'
LIBRARY = f'tract_estimator {__version__}'
"""Header ``library`` of written bags; fixed so that regenerated bags are byte-identical."""

DEFAULT_CHUNK_SIZE = 256 * 1024
"""Uncompressed chunk size [bytes]: small enough that a replay cut short loses little."""

_INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}
"""rmw's RMW_DURATION_INFINITE as rosbag2 serialises it."""

class OfferedQos(StrEnum):
    """The publisher QoS a channel records, as rosbag2 sees it through discovery."""

    SENSOR_DATA = 'best_effort'
    """Sensor data (best effort), the inputs of ``docs/interfaces.md``."""
    RELIABLE = 'reliable'
    """Reliable, the estimator's outputs."""


@functools.cache
def offered_qos_yaml(qos: OfferedQos) -> str:
    """The ``offered_qos_profiles`` channel metadata rosbag2 Jazzy writes for one publisher.

    Discovery reports neither history nor depth, so rosbag2 records ``unknown`` and 0. Cached:
    the YAML dump took ~0.7 ms, half the fixed cost of a short replay with four outputs.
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


@dataclass(slots=True)
class BagMessage:
    """One message as stored: its channel, times [ns] and CDR bytes."""

    channel: Final[BagChannel]
    log_time_ns: Final[int]
    publish_time_ns: Final[int]
    data: bytes = field(repr=False)
    """Not ``Final`` only because its ``field()`` keeps it out of the repr; never assigned."""

    def __init__(self, channel: BagChannel, log_time_ns: int, publish_time_ns: int,
                 data: bytes) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.channel = channel
        self.log_time_ns = log_time_ns
        self.publish_time_ns = publish_time_ns
        self.data = data


@dataclass(slots=True)
class RecordBatch:
    """Messages of one file of a bag as stored, in log-time order: the records, not objects.

    What a loop over every message of a long bag reads (:meth:`BagReader.record_batches`):
    each message's fields are read where its record lies
    (:func:`~tract_estimator.bag.mcap_format.message_log_time` and its siblings, at each
    position), and a writer copies the record as it is
    (:meth:`~tract_estimator.bag.mcap_writer.McapWriter.copy_record`);
    :meth:`message` makes the :class:`BagMessage` of one.

    Attributes:
        file: Which file of the bag the messages are in (0, 1, ...): channel ids are a file's.
        records: The bytes holding the Message records (each checked to be whole).
        positions: The offset of each message's record in ``records``, in log-time order.
    """

    file: Final[int]
    records: Final[bytes]
    positions: Final[list[int]]
    _channels: Final[dict[int, BagChannel]]
    _path: Final[Path]

    def __init__(self, file: int, records: bytes, positions: list[int],
                 channels: dict[int, BagChannel], path: Path) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.file = file
        self.records = records
        self.positions = positions
        self._channels = channels
        self._path = path

    def channel(self, channel_id: int) -> BagChannel:
        """The channel of this file with id ``channel_id``.

        Raises:
            BagError: The file defines no such channel.
        """
        channel = self._channels.get(channel_id)
        if channel is None:
            raise BagError(f'{self._path}: a message is on channel {channel_id}, which the file '
                           'does not define')
        return channel

    def message(self, position: int) -> BagMessage:
        """The message whose record is at ``position``.

        Raises:
            BagError: Its channel is not defined in the file.
        """
        records = self.records
        return BagMessage(self.channel(message_channel_id(records, position)),
                          message_log_time(records, position),
                          message_publish_time(records, position),
                          message_data(records, position))

    def at(self, positions: list[int]) -> RecordBatch:
        """The messages of the same records at ``positions`` instead."""
        return RecordBatch(self.file, self.records, positions, self._channels, self._path)

    def messages(self) -> list[BagMessage]:
        """Every message, in order.

        Raises:
            BagError: A message's channel is not defined in the file.
        """
        return [self.message(position) for position in self.positions]


class BagWriter(McapWriter):
    """Writes a rosbag2-compatible MCAP file, which appears under its name only when complete.

    Use as a context manager. Leaving the block normally finishes the file (indexes, summary,
    footer) and renames it into place; leaving it on an exception (KeyboardInterrupt included)
    removes what was written and leaves an existing file of that name untouched. A caller that
    wants to keep what a stopped run wrote stops the loop and leaves the block normally (the
    replay's ``should_stop`` does). OSError while writing (no space left ...) becomes an
    :class:`~tract_estimator.bag.errors.OutputError` naming the file.

    Args:
        path: Output file; its parent directories are created.
        chunk_size: Uncompressed chunk size [bytes]. Chunks are not compressed, so the bytes do
            not depend on a compressor version.
        inputs: Input files and bag directories the output must not be or lie in (see
            :func:`~tract_estimator.bag.output.check_output`).
        output_set: Stage the file in this set instead: it is renamed into place when the set is
            committed, with the run's other outputs.

    Raises:
        OutputError: The output is an input, or cannot be created.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 inputs: Iterable[str | os.PathLike[str]] = (),
                 output_set: OutputSet | None = None) -> None:
        """Check ``path``, open its temporary file and write the MCAP header."""
        self._output = (output_set.stage(path) if output_set is not None
                        else AtomicOutput(path, inputs=inputs))
        self._staged = output_set is not None
        self.path = Path(path)
        self._finished = False
        try:
            self._stream: IO[bytes] = self._output.temp_path.open('wb')
        except OSError as err:
            self._output.discard()
            raise self._output.error(err) from err
        try:
            super().__init__(self._stream, profile=PROFILE, library=LIBRARY,
                             chunk_size=chunk_size)
        except OSError as err:
            self.abort()
            raise self._output.error(err) from err
        self._schema_ids: dict[tuple[str, str, bytes], int] = {}
        self._channels: dict[tuple[str, str, str, str, bytes], int] = {}
        self._topics: dict[str, int] = {}

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self.statistics.message_count

    def __enter__(self) -> Self:
        """Return the writer."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Finish and rename the file; after an exception, remove it instead."""
        if exc is None:
            self.finish()
            return
        self.abort()
        if isinstance(exc, OSError):
            raise self._output.error(exc) from exc

    def _schema_id(self, name: str, encoding: str, data: bytes) -> int:
        key = (name, encoding, data)
        if key not in self._schema_ids:
            self._schema_ids[key] = self.register_schema(name, encoding, data)
        return self._schema_ids[key]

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
        channel_id = self.register_channel(channel.topic, channel.message_encoding, schema_id,
                                           dict(channel.metadata))
        self._channels[channel.key] = channel_id
        self._topics[channel.topic] = channel_id
        return channel_id

    def finish(self) -> None:
        """Write indexes, summary and footer, close the file and rename it into place.

        Staged in an :class:`~tract_estimator.bag.output.OutputSet`, the rename waits for the
        set. Later calls do nothing.

        Raises:
            OutputError: The file could not be written (it is removed).
        """
        if self._finished:
            return
        self._finished = True
        try:
            super().finish()
            self._stream.close()
        except OSError as err:
            self.abort()
            raise self._output.error(err) from err
        if not self._staged:
            self._output.commit()

    def abort(self) -> None:
        """Stop writing and remove the file; the output's name is left as it was."""
        self._finished = True
        with suppress(OSError):
            self._stream.close()
        self._output.discard()


def bag_files(path: str | os.PathLike[str]) -> list[Path]:
    """The MCAP files of a bag: the file itself, or those of a rosbag2 directory.

    A directory's files are the ``relative_file_paths`` of its ``metadata.yaml``, or, without
    one, every ``*.mcap`` in it.

    Raises:
        BagError: The path is missing, the metadata is unreadable or not of mcap storage, or the
            directory has no (or lists missing) ``.mcap`` files.
    """
    path = Path(path)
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
            names = [str(name) for name in info.get('relative_file_paths') or []]
            storage = info.get('storage_identifier', 'mcap')
        except (yaml.YAMLError, KeyError, TypeError, AttributeError, UnicodeDecodeError,
                OSError) as err:
            raise BagError(f'{metadata_path}: not a rosbag2 metadata file: {err}') from err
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


def _channel(schema: SchemaRecord | None, channel: ChannelRecord) -> BagChannel:
    return BagChannel(topic=channel.topic, type_name=schema.name if schema else '',
                      message_encoding=channel.message_encoding,
                      schema_encoding=schema.encoding if schema else '',
                      schema_data=schema.data if schema else b'',
                      metadata=dict(channel.metadata))


_MERGED_BATCH: Final = 1024
"""Messages per batch of :meth:`BagReader.message_batches` when files are merged."""

REPAIR_HINT = '`tract repair` rewrites a damaged or unfinished file from its readable records'
"""What the errors and warnings of a damaged file suggest."""


class _File:
    """One MCAP file of a bag, opened and checked."""

    def __init__(self, path: Path, stack: ExitStack) -> None:
        self.path = path
        try:
            self.stream: IO[bytes] = stack.enter_context(path.open('rb'))
        except OSError as err:
            raise BagError(f'{path}: cannot read: {err.strerror}') from err
        try:
            self.mcap = McapFile(self.stream, str(path))
        except NotMcapError as err:
            raise BagError(str(err)) from err
        except McapFormatError as err:
            raise BagError(f'{err} ({REPAIR_HINT})') from err
        except OSError as err:
            raise BagError(f'{path}: cannot read: {err.strerror}') from err
        note = self.mcap.scan_note
        if note is not None:
            if not self.mcap.channels:
                raise BagError(f'{path}: {note}, and no complete record defines a channel: '
                               'nothing to read (the recording was cut short before its first '
                               'chunk)')
            LOGGER.warning('%s: %s (%s)', path, note, REPAIR_HINT)
        schemas = self.mcap.schemas
        self.channels = {channel_id: _channel(schemas.get(channel.schema_id), channel)
                         for channel_id, channel in self.mcap.channels.items()}
        self.message_count = self.mcap.message_count

    def batches(self, number: int, topics: set[str] | None) -> Iterator[RecordBatch]:
        """The messages (of ``topics`` only, when given) as :class:`RecordBatch` es."""
        channels = self.channels
        ids = None if topics is None else {channel_id for channel_id, channel
                                           in channels.items() if channel.topic in topics}
        try:
            for batch in self.mcap.record_batches(ids):
                yield RecordBatch(number, batch.records, batch.positions, channels, self.path)
        except McapFormatError as err:
            raise BagError(f'{err} (after the messages read so far; {REPAIR_HINT})') from err
        except OSError as err:
            raise BagError(f'{self.path}: cannot read: {err.strerror}') from err


class BagReader:
    """Reads the messages of an MCAP bag (a file, or a rosbag2 directory of them).

    Use as a context manager. Messages come in log-time order across all files.

    Args:
        path: An ``.mcap`` file or a rosbag2 bag directory.

    Raises:
        BagError: The path is missing, or a file is not MCAP or has a damaged summary. A file
            without a summary is read by a linear scan, with a warning on :data:`LOGGER`.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        """Open every file of the bag and read its summary."""
        self.path = Path(path)
        self._stack = ExitStack()
        try:
            self.files = bag_files(self.path)
            self._files = [_File(file, self._stack) for file in self.files]
        except BaseException:
            self._stack.close()
            raise
        self._decoder = MessageDecoder(self.path)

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
        """Every channel of the files, in file and id order, deduplicated."""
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
            BagError: A file turns out damaged while reading it.
        """
        for batch in self.message_batches(topics):
            yield from batch

    def message_batches(self, topics: Iterable[str] | None = None,
                        ) -> Iterator[list[BagMessage]]:
        """:meth:`messages` in lists: a chunk's at a time (a bag of several files: merged).

        What a loop over every message of a long bag iterates: one generator step per chunk
        instead of one per message.

        Raises:
            BagError: A file turns out damaged while reading it.
        """
        if len(self._files) == 1:
            for batch in self.record_batches(topics):
                yield batch.messages()
            return
        merged: list[BagMessage] = []
        for batch in self.record_batches(topics):
            for position in batch.positions:
                merged.append(batch.message(position))
                if len(merged) >= _MERGED_BATCH:
                    yield merged
                    merged = []
        if merged:
            yield merged

    def record_batches(self, topics: Iterable[str] | None = None) -> Iterator[RecordBatch]:
        """:meth:`messages` as the records they are: a chunk's at a time, for a fast loop.

        A bag of several files is merged by log time (ties: the earlier file first); each
        batch then holds a run of messages of one chunk.

        Raises:
            BagError: A file turns out damaged while reading it.
        """
        wanted = set(topics) if topics is not None else None
        if len(self._files) == 1:
            yield from self._files[0].batches(0, wanted)
            return
        streams = [self._positions(number, file, wanted)
                   for number, file in enumerate(self._files)]
        run: RecordBatch | None = None
        for _, batch, position in heapq.merge(*streams, key=lambda entry: entry[0]):
            if run is not None and run.records is batch.records:
                run.positions.append(position)
                continue
            if run is not None:
                yield run
            run = batch.at([position])
        if run is not None:
            yield run

    @staticmethod
    def _positions(number: int, file: _File, topics: set[str] | None,
                   ) -> Iterator[tuple[int, RecordBatch, int]]:
        """Each message of one file as (log time, its batch, its position), for the merge."""
        for batch in file.batches(number, topics):
            records = batch.records
            for position in batch.positions:
                yield message_log_time(records, position), batch, position

    def decode(self, message: BagMessage) -> Any:
        """Decode a message with its channel's ``ros2msg`` schema (see :class:`MessageDecoder`).

        Raises:
            BagError: The channel is not CDR with a ``ros2msg`` schema, the schema does not
                parse, or the bytes do not match the schema.
        """
        return self._decoder.decode(message)


class MessageDecoder:
    """Decodes messages with their channel's ``ros2msg`` schema through ``mcap_ros2``.

    One parsed schema per distinct schema; every failure is a one-line BagError.

    Args:
        source: The bag the messages come from, for error messages.
    """

    def __init__(self, source: str | os.PathLike[str]) -> None:
        """A decoder with no schema parsed yet."""
        self.path = Path(source)
        self._decoders: dict[tuple[str, str, bytes], Any] = {}
        self._factory = DecoderFactory()

    def decode(self, message: BagMessage) -> Any:
        """Decode a message with its channel's ``ros2msg`` schema.

        Raises:
            BagError: The channel is not CDR with a ``ros2msg`` schema, the schema does not
                parse, or the bytes do not match the schema.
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
                # mcap_ros2's parser prints what it rejects to stderr before raising: the
                # error below says it in one line instead.
                with redirect_stderr(io.StringIO()):
                    decoder = self._factory.decoder_for(channel.message_encoding, schema)
            # A damaged schema makes mcap_ros2's parser raise what its internals meet first
            # (NameError, InvalidResourceName, lark errors, ...): untrusted input, one message.
            except Exception as err:
                raise BagError(f'{self.path}: topic {channel.topic}: cannot parse the schema '
                               f'of {channel.type_name!r}: {err or type(err).__name__}') from err
            if decoder is None:
                raise BagError(f'{self.path}: topic {channel.topic}: no decoder for '
                               f'{channel.type_name}')
            self._decoders[key] = decoder
        try:
            return decoder(message.data)
        # Likewise for bytes that do not fit the schema (struct.error, EOFError, ...).
        except Exception as err:
            raise BagError(f'{self.path}: topic {channel.topic}: message at log time '
                           f'{message.log_time_ns} ns does not decode as {channel.type_name}: '
                           f'{err or type(err).__name__}') from err


register_pickling(globals())
