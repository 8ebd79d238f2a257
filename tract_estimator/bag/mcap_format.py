"""The MCAP file format (version 0, https://mcap.dev/spec): record layouts, packed and parsed.

Every record is an opcode byte, a little-endian ``uint64`` content length and the content.
Strings are a ``uint32`` byte length and UTF-8 bytes; maps are a ``uint32`` byte length and
their entries; byte arrays a ``uint32`` (schema data) or ``uint64`` (chunk records, attachment
data) length and the bytes. This module only packs and parses records: no files, no ROS.
:mod:`tract_estimator.bag.mcap_writer` writes files with it, and
:mod:`tract_estimator.bag.mcap_reader` reads them.

The packers give the bytes ``mcap.writer.Writer`` (mcap 1.6) writes for the same record, field
for field (``tests/bag/test_mcap_format.py`` checks each against ``mcap.records``), so that the
committed bags regenerate byte for byte; nothing here imports ``mcap``.
"""

from __future__ import annotations

import struct
import sys
from array import array
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Final

from tract_estimator.compiled import register_pickling

MAGIC = b'\x89MCAP0\r\n'
"""The 8 bytes at the start and at the end of every MCAP file."""


class Opcode(IntEnum):
    """Record opcodes of the MCAP specification."""

    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    MESSAGE_INDEX = 0x07
    CHUNK_INDEX = 0x08
    ATTACHMENT = 0x09
    ATTACHMENT_INDEX = 0x0A
    STATISTICS = 0x0B
    METADATA = 0x0C
    METADATA_INDEX = 0x0D
    SUMMARY_OFFSET = 0x0E
    DATA_END = 0x0F


class McapFormatError(ValueError):
    """Bytes that are not a well-formed MCAP record (the message says which field)."""


class NotMcapError(McapFormatError):
    """A file that is not MCAP at all (it does not start with the magic bytes)."""


RECORD_HEAD = struct.Struct('<BQ')
"""Record prefix: opcode, content length [bytes]."""
MESSAGE_HEAD = struct.Struct('<BQHIQQ')
"""A Message record up to its data: prefix, channel id, sequence, log and publish time."""
MESSAGE_FIELDS = struct.Struct('<HIQQ')
"""A Message record's fields before its data."""
MESSAGE_FIXED_SIZE = MESSAGE_FIELDS.size
"""Content bytes of a Message record before its data (22)."""
FOOTER_CONTENT = struct.Struct('<QQI')
"""Footer content: summary start, summary offset start, summary CRC."""
FOOTER_SIZE = RECORD_HEAD.size + FOOTER_CONTENT.size
"""A whole Footer record [bytes] (29)."""
FOOTER_CRC_PREFIX = struct.Struct('<BQQQ')
"""What the summary CRC covers of the footer: opcode, length, the two offsets."""

_BIG_ENDIAN = sys.byteorder == 'big'
"""Whether ``array('Q')`` (C unsigned long long: 8 bytes wherever CPython runs) needs its
bytes swapped to be little-endian."""
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_CHUNK_HEAD = struct.Struct('<QQQI')
"""Chunk fields before the compression string: start, end, uncompressed size and CRC."""
_CHUNK_INDEX_HEAD = struct.Struct('<QQQQ')
_STATISTICS_HEAD = struct.Struct('<QHIIIIQQ')
_SUMMARY_OFFSET = struct.Struct('<BQQ')
_ATTACHMENT_TIMES = struct.Struct('<QQ')
_ATTACHMENT_INDEX_HEAD = struct.Struct('<QQQQQ')
_CHANNEL_IDS = struct.Struct('<HH')


def _string(value: str) -> bytes:
    encoded = value.encode('utf-8')
    return _U32.pack(len(encoded)) + encoded


def _string_map(values: dict[str, str]) -> bytes:
    entries = b''.join(_string(key) + _string(value) for key, value in values.items())
    return _U32.pack(len(entries)) + entries


def _id_map(values: dict[int, int]) -> bytes:
    """A ``map<uint16, uint64>`` (channel id -> offset or count)."""
    entries = b''.join(struct.pack('<HQ', key, value) for key, value in values.items())
    return _U32.pack(len(entries)) + entries


def record(opcode: Opcode, content: bytes) -> bytes:
    """One whole record: the opcode, the content's length and the content."""
    return RECORD_HEAD.pack(opcode, len(content)) + content


def pack_header(profile: str, library: str) -> bytes:
    """A Header record."""
    return record(Opcode.HEADER, _string(profile) + _string(library))


def pack_footer(summary_start: int, summary_offset_start: int, summary_crc: int) -> bytes:
    """A Footer record."""
    return record(Opcode.FOOTER,
                  FOOTER_CONTENT.pack(summary_start, summary_offset_start, summary_crc))


def pack_schema(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    """A Schema record."""
    return record(Opcode.SCHEMA, _U16.pack(schema_id) + _string(name) + _string(encoding)
                  + _U32.pack(len(data)) + data)


def pack_channel(channel_id: int, schema_id: int, topic: str, message_encoding: str,
                 metadata: dict[str, str]) -> bytes:
    """A Channel record."""
    return record(Opcode.CHANNEL, _CHANNEL_IDS.pack(channel_id, schema_id) + _string(topic)
                  + _string(message_encoding) + _string_map(metadata))


def pack_chunk(*, message_start_time: int, message_end_time: int, uncompressed_size: int,
               uncompressed_crc: int, compression: str, data: bytes) -> bytes:
    """A Chunk record holding ``data`` (the records, compressed with ``compression``)."""
    return pack_chunk_head(message_start_time=message_start_time,
                           message_end_time=message_end_time,
                           uncompressed_size=uncompressed_size,
                           uncompressed_crc=uncompressed_crc, compression=compression,
                           data_size=len(data)) + data


def pack_chunk_head(*, message_start_time: int, message_end_time: int, uncompressed_size: int,
                    uncompressed_crc: int, compression: str, data_size: int) -> bytes:
    """A Chunk record up to its data of ``data_size`` bytes: the record is this, then the data.

    For a writer that writes the two apart, without copying the data into the record.
    """
    fields = (_CHUNK_HEAD.pack(message_start_time, message_end_time, uncompressed_size,
                               uncompressed_crc)
              + _string(compression) + _U64.pack(data_size))
    return RECORD_HEAD.pack(Opcode.CHUNK, len(fields) + data_size) + fields


# A Message record read where it lies, in the records of a chunk (or a record read alone):
# its fields at fixed offsets from the record's start, read byte by byte (compiled: on C
# integers, no struct call, no tuple, no integer objects). Literal constants, so that the
# compiled module reads them as C constants (tests/bag/test_mcap_format.py checks them against
# MESSAGE_HEAD).
_LENGTH_AT: Final = 1
_CHANNEL_ID_AT: Final = 9
_SEQUENCE_AT: Final = 11
_LOG_TIME_AT: Final = 15
_PUBLISH_TIME_AT: Final = 23
_DATA_AT: Final = 31
"""Offsets in a Message record of its content length, fields and data [bytes]."""


def _u16_at(data: bytes, offset: int) -> int:
    return data[offset] | data[offset + 1] << 8


def _u32_at(data: bytes, offset: int) -> int:
    return (data[offset] | data[offset + 1] << 8 | data[offset + 2] << 16
            | data[offset + 3] << 24)


def _u64_at(data: bytes, offset: int) -> int:
    return (data[offset] | data[offset + 1] << 8 | data[offset + 2] << 16
            | data[offset + 3] << 24 | data[offset + 4] << 32 | data[offset + 5] << 40
            | data[offset + 6] << 48 | data[offset + 7] << 56)


def record_end(records: bytes, position: int) -> int:
    """Where the record at ``position`` of ``records`` ends: its start, head and content."""
    return position + 9 + _u64_at(records, position + _LENGTH_AT)


def message_channel_id(records: bytes, position: int) -> int:
    """The channel id of the Message record at ``position`` of ``records``."""
    return _u16_at(records, position + _CHANNEL_ID_AT)


def message_sequence(records: bytes, position: int) -> int:
    """The sequence number of the Message record at ``position`` of ``records``."""
    return _u32_at(records, position + _SEQUENCE_AT)


def message_log_time(records: bytes, position: int) -> int:
    """The log time [ns] of the Message record at ``position`` of ``records``."""
    return _u64_at(records, position + _LOG_TIME_AT)


def message_publish_time(records: bytes, position: int) -> int:
    """The publish time [ns] of the Message record at ``position`` of ``records``."""
    return _u64_at(records, position + _PUBLISH_TIME_AT)


def message_data(records: bytes, position: int) -> bytes:
    """The data of the Message record at ``position`` of ``records`` (a copy)."""
    return records[position + _DATA_AT:record_end(records, position)]


def message_data_span(records: bytes, position: int) -> tuple[int, int]:
    """Where the data of the Message record at ``position`` lies in ``records``: start, end."""
    return position + _DATA_AT, record_end(records, position)


def pack_message_index(channel_id: int, entries: list[int]) -> bytes:
    """A MessageIndex record; ``entries`` is flat: log time, offset, log time, offset, ..."""
    # An array of uint64 (what struct.pack(f'<{n}Q', *entries) gives, without a tuple of n
    # arguments and a struct compiled per length).
    packed = array('Q', entries)
    if _BIG_ENDIAN:
        packed.byteswap()
    return record(Opcode.MESSAGE_INDEX, _U16.pack(channel_id) + _U32.pack(len(entries) * 8)
                  + packed.tobytes())


@dataclass(frozen=True, slots=True)
class ChunkIndex:
    """Where one chunk is and what it holds (a ChunkIndex record).

    Attributes:
        message_start_time: Earliest message log time in the chunk [ns].
        message_end_time: Latest message log time in the chunk [ns].
        chunk_start_offset: File offset of the Chunk record [bytes].
        chunk_length: Length of the whole Chunk record [bytes].
        message_index_offsets: Channel id -> file offset of its MessageIndex record.
        message_index_length: Length of the chunk's MessageIndex records together [bytes].
        compression: ``''``, ``'zstd'`` or ``'lz4'``.
        compressed_size: Size of the chunk's records as stored [bytes].
        uncompressed_size: Size of the chunk's records uncompressed [bytes].
    """

    message_start_time: int
    message_end_time: int
    chunk_start_offset: int
    chunk_length: int
    message_index_offsets: dict[int, int] = field(hash=False)
    message_index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


def pack_chunk_index(index: ChunkIndex) -> bytes:
    """A ChunkIndex record."""
    return record(Opcode.CHUNK_INDEX, _CHUNK_INDEX_HEAD.pack(
        index.message_start_time, index.message_end_time, index.chunk_start_offset,
        index.chunk_length) + _id_map(index.message_index_offsets)
        + _U64.pack(index.message_index_length) + _string(index.compression)
        + _U64.pack(index.compressed_size) + _U64.pack(index.uncompressed_size))


@dataclass(slots=True)
class Statistics:
    """Counts and the time range of a file (the Statistics record).

    Attributes:
        message_count: Messages in the file.
        schema_count: Schemas.
        channel_count: Channels.
        attachment_count: Attachments.
        metadata_count: Metadata records.
        chunk_count: Chunks.
        message_start_time: Earliest message log time [ns] (0 without messages).
        message_end_time: Latest message log time [ns] (0 without messages).
        channel_message_counts: Channel id -> messages, for channels with any, in the order of
            each channel's first message.
    """

    message_count: int = 0
    schema_count: int = 0
    channel_count: int = 0
    attachment_count: int = 0
    metadata_count: int = 0
    chunk_count: int = 0
    message_start_time: int = 0
    message_end_time: int = 0
    channel_message_counts: dict[int, int] = field(default_factory=dict)


def pack_statistics(statistics: Statistics) -> bytes:
    """A Statistics record."""
    return record(Opcode.STATISTICS, _STATISTICS_HEAD.pack(
        statistics.message_count, statistics.schema_count, statistics.channel_count,
        statistics.attachment_count, statistics.metadata_count, statistics.chunk_count,
        statistics.message_start_time, statistics.message_end_time)
        + _id_map(statistics.channel_message_counts))


def pack_summary_offset(group_opcode: Opcode, group_start: int, group_length: int) -> bytes:
    """A SummaryOffset record: where the group of ``group_opcode`` records is."""
    return record(Opcode.SUMMARY_OFFSET,
                  _SUMMARY_OFFSET.pack(group_opcode, group_start, group_length))


def pack_data_end(data_section_crc: int) -> bytes:
    """A DataEnd record (``0``: no data section CRC)."""
    return record(Opcode.DATA_END, _U32.pack(data_section_crc))


def pack_metadata(name: str, metadata: dict[str, str]) -> bytes:
    """A Metadata record."""
    return record(Opcode.METADATA, _string(name) + _string_map(metadata))


def pack_metadata_index(offset: int, length: int, name: str) -> bytes:
    """A MetadataIndex record."""
    return record(Opcode.METADATA_INDEX, _U64.pack(offset) + _U64.pack(length) + _string(name))


def pack_attachment(*, log_time: int, create_time: int, name: str, media_type: str,
                    data: bytes, crc: int) -> bytes:
    """An Attachment record; ``crc`` covers the record content before it."""
    return record(Opcode.ATTACHMENT, _ATTACHMENT_TIMES.pack(log_time, create_time)
                  + _string(name) + _string(media_type) + _U64.pack(len(data)) + data
                  + _U32.pack(crc))


def pack_attachment_index(*, offset: int, length: int, log_time: int, create_time: int,
                          data_size: int, name: str, media_type: str) -> bytes:
    """An AttachmentIndex record."""
    return record(Opcode.ATTACHMENT_INDEX, _ATTACHMENT_INDEX_HEAD.pack(
        offset, length, log_time, create_time, data_size) + _string(name)
        + _string(media_type))


class FieldReader:
    """Reads the fields of one record's content, checking every length against its end.

    Args:
        data: The bytes holding the record.
        start: Offset of the record's content in ``data``.
        end: Offset just past the record's content.
        what: The record, for error messages (``'Chunk at offset 1234'``).
    """

    __slots__ = ('_data', '_end', '_what', 'position')

    def __init__(self, data: bytes | memoryview, start: int, end: int, what: str) -> None:
        """Read ``data[start:end]``."""
        self._data, self.position, self._end, self._what = data, start, end, what

    def _take(self, size: int, name: str) -> int:
        start = self.position
        if size < 0 or start + size > self._end:
            raise McapFormatError(f'{self._what}: field {name} runs past the end of the record')
        self.position = start + size
        return start

    def u8(self, name: str) -> int:
        """An unsigned byte."""
        return self._data[self._take(1, name)]

    def u16(self, name: str) -> int:
        """A ``uint16``."""
        return int(_U16.unpack_from(self._data, self._take(2, name))[0])

    def u32(self, name: str) -> int:
        """A ``uint32``."""
        return int(_U32.unpack_from(self._data, self._take(4, name))[0])

    def u64(self, name: str) -> int:
        """A ``uint64``."""
        return int(_U64.unpack_from(self._data, self._take(8, name))[0])

    def raw(self, size: int, name: str) -> bytes:
        """``size`` bytes."""
        start = self._take(size, name)
        return bytes(self._data[start:start + size])

    def string(self, name: str) -> str:
        """A length-prefixed UTF-8 string."""
        size = self.u32(name)
        data = self.raw(size, name)
        try:
            return data.decode('utf-8')
        except UnicodeDecodeError as err:
            raise McapFormatError(f'{self._what}: field {name} is not UTF-8') from err

    def string_map(self, name: str) -> dict[str, str]:
        """A length-prefixed ``map<string, string>``."""
        size = self.u32(name)
        start = self._take(size, name)
        end = start + size
        limit, self._end, self.position = self._end, end, start
        values: dict[str, str] = {}
        try:
            while self.position < end:
                key = self.string(f'{name} key')
                values[key] = self.string(f'{name} value')
        finally:
            self._end, self.position = limit, end
        return values

    def id_map(self, name: str) -> dict[int, int]:
        """A length-prefixed ``map<uint16, uint64>``."""
        size = self.u32(name)
        if size % 10:
            raise McapFormatError(f'{self._what}: field {name} has {size} bytes, not a '
                                  'multiple of 10')
        start = self._take(size, name)
        return {int(key): int(value) for key, value in struct.iter_unpack(
            '<HQ', self._data[start:start + size])}

    def rest(self) -> bytes:
        """Everything to the end of the record."""
        return self.raw(self._end - self.position, 'data')

    def skip_to_end(self) -> None:
        """Skip fields a newer format version may have added (the specification allows it)."""
        self.position = self._end


@dataclass(frozen=True, slots=True)
class SchemaRecord:
    """A Schema record: id, name (``pkg/msg/Type``), encoding (``ros2msg``) and data."""

    id: int
    name: str
    encoding: str
    data: bytes = field(repr=False)


@dataclass(frozen=True, slots=True)
class ChannelRecord:
    """A Channel record: id, schema id (0 for none), topic, message encoding, metadata."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str] = field(hash=False)


@dataclass(frozen=True, slots=True)
class ChunkRecord:
    """A Chunk record: the time range, the uncompressed size and CRC, and the stored records."""

    message_start_time: int
    message_end_time: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    data: bytes = field(repr=False)


@dataclass(frozen=True, slots=True)
class FooterRecord:
    """The Footer: where the summary and its offsets start (0: absent), and its CRC."""

    summary_start: int
    summary_offset_start: int
    summary_crc: int


@dataclass(frozen=True, slots=True)
class MetadataRecord:
    """A Metadata record: a name and a string map."""

    name: str
    metadata: dict[str, str] = field(hash=False)


@dataclass(frozen=True, slots=True)
class AttachmentRecord:
    """An Attachment record (its CRC already checked)."""

    log_time: int
    create_time: int
    name: str
    media_type: str
    data: bytes = field(repr=False)


def parse_schema(fields: FieldReader) -> SchemaRecord:
    """The Schema record whose content ``fields`` reads."""
    schema_id = fields.u16('id')
    name = fields.string('name')
    encoding = fields.string('encoding')
    data = fields.raw(fields.u32('data length'), 'data')
    return SchemaRecord(id=schema_id, name=name, encoding=encoding, data=data)


def parse_channel(fields: FieldReader) -> ChannelRecord:
    """The Channel record whose content ``fields`` reads."""
    channel_id = fields.u16('id')
    schema_id = fields.u16('schema_id')
    topic = fields.string('topic')
    encoding = fields.string('message_encoding')
    metadata = fields.string_map('metadata')
    return ChannelRecord(id=channel_id, schema_id=schema_id, topic=topic,
                         message_encoding=encoding, metadata=metadata)


def parse_chunk(fields: FieldReader) -> ChunkRecord:
    """The Chunk record whose content ``fields`` reads (its records still compressed)."""
    start = fields.u64('message_start_time')
    end = fields.u64('message_end_time')
    size = fields.u64('uncompressed_size')
    crc = fields.u32('uncompressed_crc')
    compression = fields.string('compression')
    data = fields.raw(fields.u64('records length'), 'records')
    return ChunkRecord(message_start_time=start, message_end_time=end, uncompressed_size=size,
                       uncompressed_crc=crc, compression=compression, data=data)


def parse_chunk_index(fields: FieldReader) -> ChunkIndex:
    """The ChunkIndex record whose content ``fields`` reads."""
    start = fields.u64('message_start_time')
    end = fields.u64('message_end_time')
    offset = fields.u64('chunk_start_offset')
    length = fields.u64('chunk_length')
    offsets = fields.id_map('message_index_offsets')
    index_length = fields.u64('message_index_length')
    compression = fields.string('compression')
    compressed = fields.u64('compressed_size')
    uncompressed = fields.u64('uncompressed_size')
    return ChunkIndex(message_start_time=start, message_end_time=end, chunk_start_offset=offset,
                      chunk_length=length, message_index_offsets=offsets,
                      message_index_length=index_length, compression=compression,
                      compressed_size=compressed, uncompressed_size=uncompressed)


def parse_statistics(fields: FieldReader) -> Statistics:
    """The Statistics record whose content ``fields`` reads."""
    return Statistics(
        message_count=fields.u64('message_count'), schema_count=fields.u16('schema_count'),
        channel_count=fields.u32('channel_count'),
        attachment_count=fields.u32('attachment_count'),
        metadata_count=fields.u32('metadata_count'), chunk_count=fields.u32('chunk_count'),
        message_start_time=fields.u64('message_start_time'),
        message_end_time=fields.u64('message_end_time'),
        channel_message_counts=fields.id_map('channel_message_counts'))


def parse_footer(fields: FieldReader) -> FooterRecord:
    """The Footer record whose content ``fields`` reads."""
    return FooterRecord(summary_start=fields.u64('summary_start'),
                        summary_offset_start=fields.u64('summary_offset_start'),
                        summary_crc=fields.u32('summary_crc'))


def parse_metadata(fields: FieldReader) -> MetadataRecord:
    """The Metadata record whose content ``fields`` reads."""
    name = fields.string('name')
    return MetadataRecord(name=name, metadata=fields.string_map('metadata'))


def parse_attachment(fields: FieldReader) -> tuple[AttachmentRecord, int]:
    """The Attachment record whose content ``fields`` reads, and its stored CRC."""
    log_time = fields.u64('log_time')
    create_time = fields.u64('create_time')
    name = fields.string('name')
    media_type = fields.string('media_type')
    data = fields.raw(fields.u64('data length'), 'data')
    crc = fields.u32('crc')
    return AttachmentRecord(log_time=log_time, create_time=create_time, name=name,
                            media_type=media_type, data=data), crc


register_pickling(globals())
