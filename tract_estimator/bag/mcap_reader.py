"""An MCAP reader of our own: the summary when there is a sound one, else a linear scan.

:class:`McapFile` opens one file and learns its schemas, channels and chunks either

- from the **summary section** (the footer points to it; its CRC is checked when the writer
  stored one), which is how every finished MCAP is read: the data section is then read chunk by
  chunk, only the chunks needed; or
- by a **linear scan** of the data section, when there is no summary: a recording cut short
  (a killed ``ros2 bag record`` or ``tract replay``), or a writer that writes none. The
  specification allows this (every record carries its length). The scan stops at the DataEnd
  record, or at the first record that does not fit in the file, and :attr:`McapFile.scan_note`
  says what was left out. The file is then read as it is; ``tract repair`` rewrites it with a
  summary and indexes.

Messages come in log-time order, ties in file order (chunk by chunk, records in chunk order),
the order ``mcap.reader.SeekingReader.iter_messages(log_time_order=True)`` gives
(``tests/bag/test_bag_fast_paths.py`` compares the two). Chunks are CRC-checked; ``zstd`` and
``lz4`` chunks are decompressed with ``zstandard`` and ``lz4``.

Every malformed byte sequence raises :class:`~tract_estimator.bag.mcap_format.McapFormatError`
(a ValueError) naming the record and field; nothing here imports ``mcap``.
"""

from __future__ import annotations

import heapq
import itertools
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO, Final

from tract_estimator.bag.mcap_format import (
    FOOTER_CRC_PREFIX,
    FOOTER_SIZE,
    MAGIC,
    MESSAGE_FIXED_SIZE,
    RECORD_HEAD,
    AttachmentRecord,
    ChannelRecord,
    ChunkIndex,
    ChunkRecord,
    FieldReader,
    McapFormatError,
    MetadataRecord,
    NotMcapError,
    Opcode,
    SchemaRecord,
    Statistics,
    message_channel_id,
    message_data,
    message_log_time,
    message_publish_time,
    message_sequence,
    parse_attachment,
    parse_channel,
    parse_chunk,
    parse_chunk_index,
    parse_footer,
    parse_metadata,
    parse_schema,
    parse_statistics,
    record_end,
)
from tract_estimator.compiled import register_pickling

MAX_CHUNK_RECORDS_SIZE = 1 << 31
"""Largest uncompressed chunk accepted [bytes]: more is a corrupt size, not a chunk (2 GiB)."""

_MESSAGE: Final = 5
"""``Opcode.MESSAGE``, a C constant of the compiled module (tests/bag/test_mcap_format.py
checks it and the two below against mcap_format)."""
_RECORD_HEAD_SIZE: Final = 9
"""``RECORD_HEAD.size``."""
_MESSAGE_FIXED_SIZE: Final = 22
"""``MESSAGE_FIXED_SIZE``."""
_SCHEMA = int(Opcode.SCHEMA)
_CHANNEL = int(Opcode.CHANNEL)

RawMessage = tuple[int, int, int, int, bytes]
"""A message as stored: log time [ns], channel id, sequence, publish time [ns], data."""
_UNCHUNKED = 'no chunk index in the summary'
_CHUNK_ENTRY = -1
_LOOSE_ENTRY = -2
"""Heap entries of a chunk not yet read and of a loose message not yet read (messages of a
chunk that was read carry their place in it, 0, 1, ...)."""


@dataclass(frozen=True, slots=True)
class ChunkPlace:
    """A chunk of the data section to read.

    Attributes:
        offset: File offset of the Chunk record.
        length: Length of the whole record [bytes].
        message_start_time: Earliest log time in it [ns].
        message_end_time: Latest log time in it [ns].
        channel_ids: The channels with messages in it; None when not known (no index).
    """

    offset: int
    length: int
    message_start_time: int
    message_end_time: int
    channel_ids: frozenset[int] | None


@dataclass(slots=True)
class MessageRecords:
    """Message records to read in turn, where they lie: in a chunk's records, or read alone.

    Their fields are read in place (:func:`~tract_estimator.bag.mcap_format.message_log_time`
    and its siblings), and a writer copies a record from here as it is
    (:meth:`~tract_estimator.bag.mcap_writer.McapWriter.copy_record`): no object per message.

    Attributes:
        records: The bytes holding the records (checked: each Message record is whole).
        positions: The offset of each Message record in ``records``, in the order to read them.
    """

    records: Final[bytes]
    positions: Final[list[int]]

    def __init__(self, records: bytes, positions: list[int]) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.records = records
        self.positions = positions

    def messages(self) -> list[RawMessage]:
        """The messages as tuples, in order."""
        records = self.records
        return [raw_message(records, position) for position in self.positions]


def raw_message(records: bytes, position: int) -> RawMessage:
    """The Message record at ``position`` of ``records`` as a tuple."""
    return (message_log_time(records, position), message_channel_id(records, position),
            message_sequence(records, position), message_publish_time(records, position),
            message_data(records, position))


@dataclass(slots=True)
class ChunkContents:
    """What one chunk holds: its Message records in file order, Schema and Channel records.

    Attributes:
        records: The chunk's uncompressed records.
        positions: The offset of each Message record in ``records``, in file order.
        ordered: Whether their log times never decrease in file order.
        schemas: The Schema records in the chunk (when asked for).
        channels: The Channel records in the chunk (when asked for).
    """

    records: bytes = b''
    positions: list[int] = field(default_factory=list)
    ordered: bool = True
    schemas: list[SchemaRecord] = field(default_factory=list)
    channels: list[ChannelRecord] = field(default_factory=list)

    @property
    def messages(self) -> list[RawMessage]:
        """The messages as tuples, in file order."""
        return MessageRecords(self.records, self.positions).messages()


_PIECE = 1 << 20
"""Decompressed bytes taken at a time [bytes]: memory grows with the data, not a header field."""


def _zstd(data: bytes, size: int, what: str) -> bytes:
    """Decompress zstd ``data``, refusing more than ``size`` bytes.

    Streamed in pieces: a frame header claiming an absurd content size (a damaged byte) must
    not make the decompressor allocate it, as ``zstandard.decompress`` would.
    """
    import zstandard

    pieces, total = [], 0
    try:
        with zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True) as reader:
            while piece := reader.read(_PIECE):
                total += len(piece)
                if total > size:
                    raise McapFormatError(f'{what}: the zstd data holds more than the '
                                          f'{size} bytes the chunk says')
                pieces.append(piece)
    except zstandard.ZstdError as err:
        raise McapFormatError(f'{what}: damaged zstd data ({err})') from err
    return b''.join(pieces)


def _lz4(data: bytes, size: int, what: str) -> bytes:
    """Decompress lz4 frame ``data``, refusing more than ``size`` bytes (streamed in pieces)."""
    import lz4.frame

    decompressor = lz4.frame.LZ4FrameDecompressor()
    pieces, total, pending = [], 0, data
    try:
        while not decompressor.eof:
            piece = decompressor.decompress(pending, max_length=_PIECE)
            pending = b''
            total += len(piece)
            if total > size:
                raise McapFormatError(f'{what}: the lz4 data holds more than the {size} bytes '
                                      'the chunk says')
            pieces.append(piece)
            if not piece and decompressor.needs_input:
                raise McapFormatError(f'{what}: the lz4 data ends before its frame does')
    except McapFormatError:
        raise
    except (RuntimeError, ValueError) as err:
        raise McapFormatError(f'{what}: damaged lz4 data ({err})') from err
    return b''.join(pieces)


def decompress(chunk: ChunkRecord, what: str) -> bytes:
    """The records of ``chunk``, decompressed and checked against its size and CRC."""
    size = chunk.uncompressed_size
    if size > MAX_CHUNK_RECORDS_SIZE:
        raise McapFormatError(f'{what}: uncompressed size {size} bytes is implausible')
    compression = chunk.compression
    if compression == '':
        data = chunk.data
    elif compression == 'zstd':
        data = _zstd(chunk.data, size, what)
    elif compression == 'lz4':
        data = _lz4(chunk.data, size, what)
    else:
        raise McapFormatError(f'{what}: unsupported compression {compression!r} (only zstd '
                              'and lz4)')
    if len(data) != size:
        raise McapFormatError(f'{what}: {len(data)} bytes of records, the chunk says {size}')
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise McapFormatError(f'{what}: CRC mismatch (the chunk is damaged)')
    return data


def chunk_contents(data: bytes, what: str, *, definitions: bool) -> ChunkContents:
    """Check a chunk's uncompressed records, find its messages, and its definitions if asked.

    Each record must fit in the chunk, and each Message record hold its fields; a Message's
    fields and data stay where they are (:class:`ChunkContents` holds their offsets). Schema
    and Channel records are parsed only with ``definitions``.
    """
    contents = ChunkContents(records=data)
    positions = contents.positions
    ordered = True
    previous = 0
    position, end = 0, len(data)
    while position < end:
        if position + _RECORD_HEAD_SIZE > end:
            raise McapFormatError(f'{what}: a record header runs past the end of the chunk')
        opcode = data[position]
        start = position + _RECORD_HEAD_SIZE
        following = record_end(data, position)
        if following > end:
            raise McapFormatError(f'{what}: a record of {following - start} bytes runs past '
                                  'the end of the chunk')
        if opcode == _MESSAGE:
            if following - start < _MESSAGE_FIXED_SIZE:
                raise McapFormatError(f'{what}: a Message record of {following - start} bytes '
                                      'is too short')
            log_time = message_log_time(data, position)
            if positions and log_time < previous:
                ordered = False
            previous = log_time
            positions.append(position)
        elif definitions and opcode == _SCHEMA:
            contents.schemas.append(parse_schema(FieldReader(data, start, following,
                                                             f'{what}: Schema')))
        elif definitions and opcode == _CHANNEL:
            contents.channels.append(parse_channel(FieldReader(data, start, following,
                                                               f'{what}: Channel')))
        position = following
    contents.ordered = ordered
    return contents


@dataclass(slots=True)
class ScanResult:
    """What a linear scan of the data section found.

    Attributes:
        profile: The Header's profile ('' if the header is unreadable).
        library: The Header's library.
        schemas: Schemas by id, the first definition of each id.
        channels: Channels by id, the first definition of each id.
        chunks: The chunks, in file order.
        loose: Messages outside chunks: (log time, file offset, length) of each record.
        metadata: Metadata records, in file order.
        attachments: Attachment records, in file order.
        end: File offset where the scan stopped.
        complete: Whether it stopped at a DataEnd or Footer record (else at the end of the
            file, or at a record that does not fit in it).
        dropped_chunks: Chunks skipped as damaged (lenient scans only), with the reason.
        messages: Messages seen (in chunks and outside).
    """

    profile: str = ''
    library: str = ''
    schemas: dict[int, SchemaRecord] = field(default_factory=dict)
    channels: dict[int, ChannelRecord] = field(default_factory=dict)
    chunks: list[ChunkPlace] = field(default_factory=list)
    loose: list[tuple[int, int, int]] = field(default_factory=list)
    metadata: list[MetadataRecord] = field(default_factory=list)
    attachments: list[AttachmentRecord] = field(default_factory=list)
    end: int = 0
    complete: bool = False
    dropped_chunks: list[str] = field(default_factory=list)
    messages: int = 0


class McapFile:
    """One MCAP file opened for reading (see the module docstring).

    Args:
        stream: The file, opened in binary mode (seekable).
        name: The file's name, for messages.

    Raises:
        McapFormatError: Not an MCAP file, a damaged summary, or a damaged record met by the scan.
    """

    def __init__(self, stream: IO[bytes], name: str) -> None:
        """Read the summary, or scan the data section when there is none."""
        self._stream = stream
        self.name = name
        self.size = os.fstat(stream.fileno()).st_size
        stream.seek(0)
        if stream.read(len(MAGIC)) != MAGIC:
            raise NotMcapError(f'{name}: not an MCAP file (it does not start with the MCAP '
                               'magic bytes)')
        self.schemas: dict[int, SchemaRecord] = {}
        self.channels: dict[int, ChannelRecord] = {}
        self.chunks: list[ChunkPlace] = []
        self.loose: list[tuple[int, int, int]] = []
        self.statistics: Statistics | None = None
        self.scan_note: str | None = None
        """Why the file was read by a scan, and what the scan left out; None from a summary."""
        reason = self._read_summary()
        if reason is not None:
            scan = scan_data_section(stream, self.size, name, lenient=False)
            for schema_id, schema in scan.schemas.items():
                self.schemas.setdefault(schema_id, schema)
            for channel_id, channel in scan.channels.items():
                self.channels.setdefault(channel_id, channel)
            self.chunks, self.loose = scan.chunks, scan.loose
            tail = self.size - scan.end
            left = ('' if scan.complete or tail == 0 else
                    f'; the last {tail} bytes (an incomplete record) are left out')
            if reason != _UNCHUNKED:
                self.scan_note = (f'{reason}: read by a linear scan ({scan.messages} '
                                  f'messages){left}')

    @property
    def message_count(self) -> int | None:
        """Messages in the file, from the summary's statistics; None without them."""
        return self.statistics.message_count if self.statistics is not None else None

    def _read_at(self, offset: int, size: int) -> bytes:
        self._stream.seek(offset)
        data = self._stream.read(size)
        if len(data) != size:
            raise McapFormatError(f'{self.name}: {size} bytes at offset {offset} run past the '
                                  f'end of the file ({self.size} bytes)')
        return data

    def _read_summary(self) -> str | None:
        """Read the summary section; the reason to scan the data section too, if there is one.

        :data:`_UNCHUNKED` (a sound summary, but messages outside chunks, which only a scan
        finds) is no fault of the file; any other reason is.
        """
        if self.size < len(MAGIC) * 2 + FOOTER_SIZE:
            return 'no footer (the file is cut short)'
        tail = self._read_at(self.size - FOOTER_SIZE - len(MAGIC), FOOTER_SIZE + len(MAGIC))
        opcode, length = RECORD_HEAD.unpack_from(tail)
        if tail[FOOTER_SIZE:] != MAGIC or opcode != Opcode.FOOTER or length != FOOTER_SIZE - 9:
            return 'no footer (the file is cut short)'
        footer = parse_footer(FieldReader(tail, RECORD_HEAD.size, FOOTER_SIZE,
                                          f'{self.name}: Footer'))
        footer_offset = self.size - FOOTER_SIZE - len(MAGIC)
        if footer.summary_start == 0:
            return 'no summary section'
        if not len(MAGIC) <= footer.summary_start <= footer_offset:
            raise McapFormatError(f'{self.name}: the footer points to a summary at offset '
                                  f'{footer.summary_start}, outside the file')
        summary = self._read_at(footer.summary_start, footer_offset - footer.summary_start)
        if footer.summary_crc != 0:
            crc = zlib.crc32(FOOTER_CRC_PREFIX.pack(
                Opcode.FOOTER, FOOTER_SIZE - 9, footer.summary_start,
                footer.summary_offset_start), zlib.crc32(summary))
            if crc != footer.summary_crc:
                raise McapFormatError(f'{self.name}: the summary section is damaged (CRC '
                                      'mismatch)')
        chunk_indexes: list[ChunkIndex] = []
        for opcode, fields in records_of(summary, f'{self.name}: summary'):
            if opcode == Opcode.SCHEMA:
                schema = parse_schema(fields)
                self.schemas.setdefault(schema.id, schema)
            elif opcode == Opcode.CHANNEL:
                channel = parse_channel(fields)
                self.channels.setdefault(channel.id, channel)
            elif opcode == Opcode.CHUNK_INDEX:
                chunk_indexes.append(parse_chunk_index(fields))
            elif opcode == Opcode.STATISTICS:
                self.statistics = parse_statistics(fields)
        for index in chunk_indexes:
            if index.chunk_start_offset + index.chunk_length > footer.summary_start:
                raise McapFormatError(f'{self.name}: the summary lists a chunk at offset '
                                      f'{index.chunk_start_offset} past the data section')
        messages = self.statistics.message_count if self.statistics is not None else None
        if not chunk_indexes and messages != 0:
            return _UNCHUNKED
        if chunk_indexes and not self.channels:
            return 'no channels in the summary'
        self.chunks = [ChunkPlace(offset=index.chunk_start_offset, length=index.chunk_length,
                                  message_start_time=index.message_start_time,
                                  message_end_time=index.message_end_time,
                                  channel_ids=frozenset(index.message_index_offsets) or None)
                       for index in chunk_indexes]
        return None

    def read_chunk(self, place: ChunkPlace) -> ChunkContents:
        """The messages of one chunk, in file order."""
        return read_chunk(self._stream, self.size, place, self.name)

    def messages(self, channel_ids: set[int] | None = None) -> Iterator[RawMessage]:
        """The messages (of ``channel_ids`` only, when given) in log-time order."""
        for batch in self.record_batches(channel_ids):
            yield from batch.messages()

    def message_batches(self, channel_ids: set[int] | None = None) -> Iterator[list[RawMessage]]:
        """:meth:`messages` in lists, one per chunk when chunks do not overlap in time."""
        for batch in self.record_batches(channel_ids):
            yield batch.messages()

    def record_batches(self, channel_ids: set[int] | None = None,
                       ) -> Iterator[MessageRecords]:
        """:meth:`messages` as the records they are, a chunk's at a time if chunks do not overlap.

        Reading chunk by chunk is the fast path: a chunk's messages need sorting only if it
        holds them out of order. Overlapping chunks, or messages outside chunks, are merged
        (one record at a time).
        """
        chunks = [place for place in self.chunks if channel_ids is None
                  or place.channel_ids is None or place.channel_ids & channel_ids]
        ordered = sorted(chunks, key=lambda place: (place.message_start_time, place.offset))
        sequential = not self.loose and all(
            earlier.message_end_time < later.message_start_time
            or (earlier.message_end_time == later.message_start_time
                and earlier.offset < later.offset)
            for earlier, later in itertools.pairwise(ordered))
        if not sequential:
            yield from self._merged(ordered, channel_ids)
            return
        for place in ordered:
            contents = self.read_chunk(place)
            records, positions = contents.records, contents.positions
            if channel_ids is not None:
                positions = [position for position in positions
                             if message_channel_id(records, position) in channel_ids]
            if not contents.ordered:
                positions.sort(key=lambda position: message_log_time(records, position))
            yield MessageRecords(records, positions)

    def _merged(self, chunks: list[ChunkPlace],
                channel_ids: set[int] | None) -> Iterator[MessageRecords]:
        """Chunks and loose messages merged by (log time, file offset, place in the chunk).

        A chunk is read when its start time comes up, and a loose message when its own time
        does, as mcap's reader does: the heap holds the chunks read but not yet yielded.
        """
        heap: list[tuple[int, int, int, ChunkPlace | tuple[int, int] | MessageRecords]] = [
            (place.message_start_time, place.offset, _CHUNK_ENTRY, place) for place in chunks]
        heap.extend((log_time, offset, _LOOSE_ENTRY, (offset, length))
                    for log_time, offset, length in self.loose)
        heapq.heapify(heap)
        while heap:
            _, offset, kind, item = heapq.heappop(heap)
            if kind == _CHUNK_ENTRY:
                assert isinstance(item, ChunkPlace)
                contents = self.read_chunk(item)
                records = contents.records
                for number, position in enumerate(contents.positions):
                    if channel_ids is None or (
                            message_channel_id(records, position) in channel_ids):
                        heapq.heappush(heap, (message_log_time(records, position), offset,
                                              number, MessageRecords(records, [position])))
            elif kind == _LOOSE_ENTRY:
                loose_offset, length = item  # type: ignore[misc]
                record = read_loose_record(self._stream, loose_offset, length, self.name)
                if channel_ids is None or message_channel_id(record, 0) in channel_ids:
                    yield MessageRecords(record, [0])
            else:
                assert isinstance(item, MessageRecords)
                yield item


def _read_at(stream: IO[bytes], offset: int, size: int, name: str) -> bytes:
    stream.seek(offset)
    data = stream.read(size)
    if len(data) != size:
        raise McapFormatError(f'{name}: {size} bytes at offset {offset} run past the end of '
                              'the file')
    return data


def read_chunk(stream: IO[bytes], file_size: int, place: ChunkPlace, name: str, *,
               definitions: bool = False) -> ChunkContents:
    """The records of the chunk at ``place`` in ``stream`` (a file of ``file_size`` bytes).

    Messages in file order; Schema and Channel records too if ``definitions``.
    """
    what = f'{name}: chunk at offset {place.offset}'
    if place.length < RECORD_HEAD.size or place.offset + place.length > file_size:
        raise McapFormatError(f'{what}: {place.length} bytes do not fit in the file')
    data = _read_at(stream, place.offset, place.length, name)
    opcode, length = RECORD_HEAD.unpack_from(data)
    if opcode != Opcode.CHUNK or RECORD_HEAD.size + length != place.length:
        raise McapFormatError(f'{what}: not a Chunk record of the indexed length')
    chunk = parse_chunk(FieldReader(data, RECORD_HEAD.size, place.length, what))
    return chunk_contents(decompress(chunk, what), what, definitions=definitions)


def read_loose_record(stream: IO[bytes], offset: int, length: int, name: str) -> bytes:
    """The whole Message record at ``offset`` (outside chunks), of content ``length`` bytes."""
    return _read_at(stream, offset, RECORD_HEAD.size + length, name)


def read_loose_message(stream: IO[bytes], offset: int, length: int, name: str) -> RawMessage:
    """The Message record at ``offset`` (outside chunks), of content ``length`` bytes."""
    return raw_message(read_loose_record(stream, offset, length, name), 0)


def records_of(data: bytes, what: str) -> Iterator[tuple[int, FieldReader]]:
    """The records of a section held in ``data``: opcode and a reader of the content."""
    position, end = 0, len(data)
    while position < end:
        if position + RECORD_HEAD.size > end:
            raise McapFormatError(f'{what}: a record header runs past the end')
        opcode, length = RECORD_HEAD.unpack_from(data, position)
        start = position + RECORD_HEAD.size
        if start + length > end:
            raise McapFormatError(f'{what}: a record of {length} bytes at offset {position} '
                                  'runs past the end')
        position = start + length
        yield opcode, FieldReader(data, start, position, f'{what}: record of opcode {opcode}')


def scan_data_section(stream: IO[bytes], size: int, name: str, *,
                      lenient: bool) -> ScanResult:
    """Read the data section record by record from just after the magic.

    Args:
        stream: The file (seekable, binary).
        size: The file's size [bytes].
        name: The file's name, for messages.
        lenient: Skip a damaged chunk (noted in ``dropped_chunks``) instead of raising, and
            stop at a damaged record outside chunks instead of raising (what a repair wants).

    Raises:
        McapFormatError: A damaged record, unless ``lenient``.
    """
    result = ScanResult()
    position = len(MAGIC)
    stream.seek(position)
    while True:
        head = stream.read(RECORD_HEAD.size)
        if len(head) < RECORD_HEAD.size:
            break
        opcode, length = RECORD_HEAD.unpack(head)
        start = position + RECORD_HEAD.size
        if length > size - start:
            break
        if opcode == Opcode.DATA_END or opcode == Opcode.FOOTER:
            result.complete = True
            break
        if opcode == Opcode.MESSAGE_INDEX:
            stream.seek(length, os.SEEK_CUR)
            position = start + length
            continue
        content = stream.read(length)
        what = f'{name}: record at offset {position}'
        try:
            _scan_record(result, opcode, content, position, what)
        except McapFormatError as err:
            if not lenient:
                raise
            if opcode == Opcode.CHUNK:
                result.dropped_chunks.append(str(err))
            else:
                break
        position = start + length
    result.end = position
    return result


def _scan_record(result: ScanResult, opcode: int, content: bytes, position: int,
                 what: str) -> None:
    fields = FieldReader(content, 0, len(content), what)
    if opcode == Opcode.HEADER:
        result.profile = fields.string('profile')
        result.library = fields.string('library')
    elif opcode == Opcode.SCHEMA:
        schema = parse_schema(fields)
        result.schemas.setdefault(schema.id, schema)
    elif opcode == Opcode.CHANNEL:
        channel = parse_channel(fields)
        result.channels.setdefault(channel.id, channel)
    elif opcode == Opcode.MESSAGE:
        if len(content) < MESSAGE_FIXED_SIZE:
            raise McapFormatError(f'{what}: a Message record of {len(content)} bytes is too '
                                  'short')
        log_time = struct.unpack_from('<Q', content, 6)[0]
        result.loose.append((log_time, position, len(content)))
        result.messages += 1
    elif opcode == Opcode.CHUNK:
        chunk = parse_chunk(fields)
        contents = chunk_contents(decompress(chunk, what), what, definitions=True)
        for schema in contents.schemas:
            result.schemas.setdefault(schema.id, schema)
        for channel in contents.channels:
            result.channels.setdefault(channel.id, channel)
        records, positions = contents.records, contents.positions
        if positions:
            times = [message_log_time(records, place) for place in positions]
            result.chunks.append(ChunkPlace(
                offset=position, length=RECORD_HEAD.size + len(content),
                message_start_time=min(times), message_end_time=max(times),
                channel_ids=frozenset(message_channel_id(records, place)
                                      for place in positions)))
            result.messages += len(positions)
    elif opcode == Opcode.METADATA:
        result.metadata.append(parse_metadata(fields))
    elif opcode == Opcode.ATTACHMENT:
        attachment, crc = parse_attachment(fields)
        if crc != 0 and zlib.crc32(content[:-4]) != crc:
            raise McapFormatError(f'{what}: attachment {attachment.name!r}: CRC mismatch')
        result.attachments.append(attachment)


register_pickling(globals())
