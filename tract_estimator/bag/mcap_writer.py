"""An MCAP writer of our own: chunked, uncompressed, indexed, with a summary; no ROS in it.

It writes what ``mcap.writer.Writer`` (mcap 1.6) writes with ``compression=NONE``,
``index_types=ALL``, ``enable_crcs=True`` and its other defaults, byte for byte
(``tests/bag/test_bag_fast_paths.py`` compares the two), so that regenerated bags stay
identical:

- the magic and a Header;
- Schema and Channel records go into the open chunk as they are added; a chunk is closed once
  its records pass ``chunk_size`` bytes (checked after each record), but never without a
  message, so records added after the last message appear in the summary only;
- each chunk is followed by one MessageIndex per channel with messages in it, in the order of
  each channel's first message there; Metadata and Attachment records go straight into the data
  section, between chunks;
- then a DataEnd (no data CRC), the summary (every Schema, every Channel, Statistics, the
  ChunkIndex, AttachmentIndex and MetadataIndex records, each group listed by a SummaryOffset,
  empty groups too), the Footer with the summary CRC, and the magic.

A message copied from another MCAP file's records (:meth:`McapWriter.copy_record`) and the
messages of one log time on several channels (:meth:`McapWriter.write_messages`) give the bytes
:meth:`McapWriter.write` gives for each. Positions are counted here rather than asked of the
stream, so any binary stream will do.
"""

from __future__ import annotations

import struct
import zlib
from typing import IO, Any, Final

from tract_estimator.bag.mcap_format import (
    FOOTER_CONTENT,
    FOOTER_CRC_PREFIX,
    MAGIC,
    MESSAGE_HEAD,
    ChunkIndex,
    McapFormatError,
    Opcode,
    Statistics,
    message_channel_id,
    message_log_time,
    message_publish_time,
    message_sequence,
    pack_attachment,
    pack_attachment_index,
    pack_channel,
    pack_chunk_head,
    pack_chunk_index,
    pack_data_end,
    pack_footer,
    pack_header,
    pack_message_index,
    pack_metadata,
    pack_metadata_index,
    pack_schema,
    pack_statistics,
    pack_summary_offset,
    record_end,
)

# Literal constants: the compiled module reads them as C constants, not from its globals per
# message (tests/bag/test_mcap_format.py checks them against mcap_format).
_MESSAGE: Final = 5
"""``Opcode.MESSAGE``."""
_MESSAGE_FIXED_SIZE: Final = 22
"""``MESSAGE_FIXED_SIZE``."""
_MESSAGE_HEAD_SIZE: Final = 31
"""``MESSAGE_HEAD.size``."""
_MESSAGE_PREFIX: Final = struct.Struct('<BQHI')
"""A Message record up to its times: opcode, length, channel id, sequence."""
_MESSAGE_TIMES: Final = struct.Struct('<QQ')
"""A Message record's log and publish time."""
_MAX_CHANNEL_ID: Final = 0xFFFF
"""Channel ids are ``uint16``."""


class McapWriter:
    """Writes one MCAP file into ``stream``, from the current position on.

    Call :meth:`finish` once at the end; the stream is left open.

    Args:
        stream: A binary stream positioned at the file's start.
        profile: Header profile (``ros2``).
        library: Header library, the writer's name and version.
        chunk_size: Uncompressed chunk size [bytes] after which a chunk is closed.
    """

    def __init__(self, stream: IO[bytes], *, profile: str, library: str,
                 chunk_size: int) -> None:
        """Write the magic and the Header."""
        self._stream = stream
        self._offset = 0
        self._chunk_size = chunk_size
        self._chunk = bytearray()
        """The open chunk's records (one buffer added to: no list of parts joined at the end)."""
        self._chunk_length = 0
        """Their length [bytes]."""
        self._chunk_messages = 0
        self._chunk_start_time = 0
        self._chunk_end_time = 0
        self._chunk_entries: dict[int, list[Any]] = {}
        """Channel id -> flat (log time, offset in the chunk) pairs of the open chunk (integer
        objects: a log time several messages share is made one once)."""
        self._entries_by_id: list[list[Any] | None] = []
        """The same lists by channel id (None: no message of the channel in the open chunk),
        found by index per message instead of a dictionary lookup."""
        self._run_records: bytes | None = None
        self._run_start = 0
        self._run_end = 0
        """Records copied as they are and not yet added to the chunk: ``_run_records[
        _run_start:_run_end]``, consecutive records of one buffer (added as one slice)."""
        self._schema_records: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._pack_message_head = MESSAGE_HEAD.pack
        self._prefix_sizes: list[int] = []
        self._prefixes: list[bytes] = []
        """By channel id: the data length of the channel's last record of
        :meth:`write_messages`, and its packed :data:`_MESSAGE_PREFIX` (sequence 0)."""
        self.statistics = Statistics()
        """Counts and time range; the Statistics record of the summary. The message count is
        that of the messages written so far, the time range and the per-channel counts those of
        the chunks closed so far (all messages after :meth:`finish`)."""
        self._write(MAGIC + pack_header(profile, library))

    def _write(self, data: bytes | bytearray) -> None:
        self._stream.write(data)
        self._offset += len(data)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a Schema record; return its id (1, 2, ...)."""
        schema_id = len(self._schema_records) + 1
        packed = pack_schema(schema_id, name, encoding, data)
        self._schema_records.append(packed)
        self.statistics.schema_count += 1
        self._add_to_chunk(packed)
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                    metadata: dict[str, str]) -> int:
        """Add a Channel record (``schema_id`` 0 for none); return its id (1, 2, ...)."""
        channel_id = len(self._channel_records) + 1
        packed = pack_channel(channel_id, schema_id, topic, message_encoding, metadata)
        self._channel_records.append(packed)
        self.statistics.channel_count += 1
        self._add_to_chunk(packed)
        return channel_id

    def write(self, channel_id: int, log_time_ns: int, data: bytes, *,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Add a Message record; ``publish_time_ns`` defaults to the log time (as rosbag2)."""
        offset = self._index(channel_id, log_time_ns, log_time_ns)
        if self._run_records is not None:
            self._add_run()
        chunk = self._chunk
        chunk += self._pack_message_head(
            _MESSAGE, _MESSAGE_FIXED_SIZE + len(data), channel_id, sequence, log_time_ns,
            log_time_ns if publish_time_ns is None else publish_time_ns)
        chunk += data
        self._chunk_length = offset + _MESSAGE_HEAD_SIZE + len(data)
        if self._chunk_length > self._chunk_size:
            self._finish_chunk()

    def copy_record(self, channel_id: int, records: bytes, position: int) -> None:
        """Add the Message record at ``position`` of ``records`` (as another file holds it).

        What :meth:`write` adds for its data, log and publish time on ``channel_id`` with
        sequence 0, byte for byte: the record itself when it is on ``channel_id`` with
        sequence 0 already (its bytes, no head packed; records copied one after the other
        from one buffer are added together), else its data with a new head.

        Raises:
            McapFormatError: There is no whole Message record at ``position``.
        """
        size = len(records)
        if not (position >= 0 and position + _MESSAGE_HEAD_SIZE <= size
                and records[position] == _MESSAGE):
            raise McapFormatError(f'no Message record at offset {position} of the records')
        end = record_end(records, position)
        if not position + _MESSAGE_HEAD_SIZE <= end <= size:
            raise McapFormatError(f'the Message record at offset {position} of the records '
                                  'does not fit in them')
        log_time_ns = message_log_time(records, position)
        if (message_channel_id(records, position) != channel_id
                or message_sequence(records, position) != 0):
            self.write(channel_id, log_time_ns, records[position + _MESSAGE_HEAD_SIZE:end],
                       publish_time_ns=message_publish_time(records, position))
            return
        offset = self._index(channel_id, log_time_ns, log_time_ns)
        if records is self._run_records and position == self._run_end:
            self._run_end = end
        else:
            if self._run_records is not None:
                self._add_run()
            self._run_records, self._run_start, self._run_end = records, position, end
        self._chunk_length = offset + end - position
        if self._chunk_length > self._chunk_size:
            self._finish_chunk()

    def write_messages(self, channel_ids: tuple[int, ...], log_time_ns: int,
                       messages: list[bytes]) -> None:
        """Add one Message record per channel, its message the one of the same index.

        All at ``log_time_ns`` (the publish time too), sequence 0: what :meth:`write` adds
        for each in turn, byte for byte (a chunk may close between them), with the two times
        packed once and each record's opcode, length, channel id and sequence kept packed
        per channel.
        """
        if len(messages) != len(channel_ids):
            raise ValueError(f'{len(messages)} messages for {len(channel_ids)} channels')
        times = _MESSAGE_TIMES.pack(log_time_ns, log_time_ns)
        log_time: Any = log_time_ns  # one integer object for every entry
        sizes, prefixes = self._prefix_sizes, self._prefixes
        for number in range(len(channel_ids)):
            channel_id = channel_ids[number]
            data = messages[number]
            size = len(data)
            offset = self._index(channel_id, log_time_ns, log_time)
            if sizes[channel_id] == size:  # _index made the lists long enough
                prefix = prefixes[channel_id]
            else:
                prefix = prefixes[channel_id] = _MESSAGE_PREFIX.pack(
                    _MESSAGE, _MESSAGE_FIXED_SIZE + size, channel_id, 0)
                sizes[channel_id] = size
            if self._run_records is not None:
                self._add_run()
            chunk = self._chunk
            chunk += prefix
            chunk += times
            chunk += data
            self._chunk_length = offset + _MESSAGE_HEAD_SIZE + size
            if self._chunk_length > self._chunk_size:
                self._finish_chunk()

    def _index(self, channel_id: int, log_time_ns: int, log_time: Any) -> int:
        """Count a message of the open chunk and index it; its offset in the chunk.

        ``log_time`` is ``log_time_ns`` as the entry keeps it (a caller with one object for
        several messages passes that).
        """
        by_id = self._entries_by_id
        entries = by_id[channel_id] if 0 <= channel_id < len(by_id) else None
        if entries is None:
            if not 0 <= channel_id <= _MAX_CHANNEL_ID:
                raise McapFormatError(f'channel id {channel_id} is not a uint16')
            entries = self._chunk_entries[channel_id] = []
            while len(by_id) <= channel_id:
                by_id.append(None)
                self._prefix_sizes.append(-1)
                self._prefixes.append(b'')
            by_id[channel_id] = entries
        self.statistics.message_count += 1
        if self._chunk_messages == 0 or log_time_ns < self._chunk_start_time:
            self._chunk_start_time = log_time_ns
        if log_time_ns > self._chunk_end_time:
            self._chunk_end_time = log_time_ns
        offset = self._chunk_length
        entries.append(log_time)
        entries.append(offset)
        self._chunk_messages += 1
        return offset

    def _add_run(self) -> None:
        """Add the records copied as they are to the chunk."""
        records = self._run_records
        if records is not None:
            self._chunk += records[self._run_start:self._run_end]
            self._run_records = None

    def _add_to_chunk(self, packed: bytes) -> None:
        """Add a Schema or Channel record to the open chunk, and close it when it is full."""
        if self._run_records is not None:
            self._add_run()
        self._chunk += packed
        self._chunk_length += len(packed)
        if self._chunk_length > self._chunk_size:
            self._finish_chunk()

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        """Add a Metadata record to the data section (and its index to the summary)."""
        packed = pack_metadata(name, metadata)
        self._metadata_indexes.append(pack_metadata_index(self._offset, len(packed), name))
        self.statistics.metadata_count += 1
        self._write(packed)

    def add_attachment(self, *, log_time_ns: int, create_time_ns: int, name: str,
                       media_type: str, data: bytes) -> None:
        """Add an Attachment record to the data section (and its index to the summary)."""
        unchecked = pack_attachment(log_time=log_time_ns, create_time=create_time_ns,
                                    name=name, media_type=media_type, data=data, crc=0)
        crc = zlib.crc32(memoryview(unchecked)[9:-4])
        packed = unchecked[:-4] + crc.to_bytes(4, 'little')
        self._attachment_indexes.append(pack_attachment_index(
            offset=self._offset, length=len(packed), log_time=log_time_ns,
            create_time=create_time_ns, data_size=len(data), name=name, media_type=media_type))
        self.statistics.attachment_count += 1
        self._write(packed)

    def _finish_chunk(self) -> None:
        """Write the open chunk and its message indexes, if it holds a message."""
        if self._chunk_messages == 0:
            return
        if self._run_records is not None:
            self._add_run()
        # The file's time range and per-channel counts, a chunk at a time: the same values,
        # and channels in the same order of first message, as counted per message.
        statistics = self.statistics
        if statistics.chunk_count == 0 or self._chunk_start_time < statistics.message_start_time:
            statistics.message_start_time = self._chunk_start_time
        if self._chunk_end_time > statistics.message_end_time:
            statistics.message_end_time = self._chunk_end_time
        counts = statistics.channel_message_counts
        for channel_id, entries in self._chunk_entries.items():
            counts[channel_id] = counts.get(channel_id, 0) + len(entries) // 2
        statistics.chunk_count += 1
        records = self._chunk
        head = pack_chunk_head(message_start_time=self._chunk_start_time,
                               message_end_time=self._chunk_end_time,
                               uncompressed_size=len(records),
                               uncompressed_crc=zlib.crc32(records), compression='',
                               data_size=len(records))
        chunk_start = self._offset
        self._write(head)  # then the records themselves: not copied into one record
        self._write(records)
        chunk_length = len(head) + len(records)
        index_start = position = self._offset
        offsets: dict[int, int] = {}
        indexes = []
        for channel_id, entries in self._chunk_entries.items():
            offsets[channel_id] = position
            packed = pack_message_index(channel_id, entries)
            indexes.append(packed)
            position += len(packed)
        self._write(b''.join(indexes))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start_time, message_end_time=self._chunk_end_time,
            chunk_start_offset=chunk_start, chunk_length=chunk_length,
            message_index_offsets=offsets, message_index_length=position - index_start,
            compression='', compressed_size=len(records), uncompressed_size=len(records)))
        self._chunk = bytearray()
        self._chunk_length = 0
        self._chunk_messages = 0
        self._chunk_start_time = self._chunk_end_time = 0
        for channel_id in self._chunk_entries:
            self._entries_by_id[channel_id] = None
        self._chunk_entries = {}

    def finish(self) -> None:
        """Close the last chunk, write DataEnd, the summary, the Footer and the magic."""
        self._finish_chunk()
        self._write(pack_data_end(0))
        summary_start = self._offset
        summary = bytearray()
        offsets = []
        for opcode, group in (
                (Opcode.SCHEMA, self._schema_records), (Opcode.CHANNEL, self._channel_records),
                (Opcode.STATISTICS, [pack_statistics(self.statistics)]),
                (Opcode.CHUNK_INDEX, [pack_chunk_index(index) for index in self._chunk_indexes]),
                (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
                (Opcode.METADATA_INDEX, self._metadata_indexes)):
            records = b''.join(group)
            offsets.append(pack_summary_offset(opcode, summary_start + len(summary),
                                               len(records)))
            summary += records
        summary_offset_start = summary_start + len(summary)
        summary += b''.join(offsets)
        crc = zlib.crc32(summary)
        crc = zlib.crc32(FOOTER_CRC_PREFIX.pack(Opcode.FOOTER, FOOTER_CONTENT.size,
                                                summary_start, summary_offset_start), crc)
        self._write(summary)
        self._write(pack_footer(summary_start, summary_offset_start, crc) + MAGIC)
