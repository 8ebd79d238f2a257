"""Our MCAP records, writer and reader against mcap's own (the reference implementation)."""

from __future__ import annotations

import dataclasses
import io
import struct
import zlib
from pathlib import Path

import lz4.frame
import pytest
import zstandard
from mcap import records as mcap_records
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from tract_estimator.bag.mcap_format import (
    ChunkIndex,
    ChunkRecord,
    FieldReader,
    McapFormatError,
    Opcode,
    Statistics,
    pack_attachment_index,
    pack_channel,
    pack_chunk,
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
    parse_channel,
    parse_chunk_index,
    parse_schema,
    parse_statistics,
)
from tract_estimator.bag.mcap_reader import McapFile, decompress
from tract_estimator.bag.mcap_writer import McapWriter


def _mcap(record: mcap_records.McapRecord) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return bytes(builder.end())


def test_records_pack_as_mcap_writes_them() -> None:
    """Every record we pack has the bytes mcap.records writes for the same fields."""
    metadata = {'offered_qos_profiles': '- history: unknown', 'topic_type_hash': 'RIHS01_ab'}
    index = ChunkIndex(message_start_time=5, message_end_time=9, chunk_start_offset=100,
                       chunk_length=200, message_index_offsets={1: 300, 3: 340},
                       message_index_length=80, compression='', compressed_size=150,
                       uncompressed_size=150)
    statistics = Statistics(message_count=7, schema_count=2, channel_count=3,
                            attachment_count=1, metadata_count=4, chunk_count=2,
                            message_start_time=5, message_end_time=99,
                            channel_message_counts={2: 4, 1: 3})
    pairs = [
        (pack_header('ros2', 'lib 1'), mcap_records.Header('ros2', 'lib 1')),
        (pack_footer(10, 20, 30), mcap_records.Footer(10, 20, 30)),
        (pack_schema(2, 'pkg/msg/T', 'ros2msg', b'int8 x\xc3\xa9'),
         mcap_records.Schema(id=2, name='pkg/msg/T', encoding='ros2msg', data=b'int8 x\xc3\xa9')),
        (pack_channel(3, 2, '/t\u00e9', 'cdr', metadata),
         mcap_records.Channel(id=3, schema_id=2, topic='/t\u00e9', message_encoding='cdr',
                              metadata=metadata)),
        (pack_chunk(message_start_time=1, message_end_time=2, uncompressed_size=3,
                    uncompressed_crc=4, compression='', data=b'abc'),
         mcap_records.Chunk(compression='', data=b'abc', message_start_time=1,
                            message_end_time=2, uncompressed_crc=4, uncompressed_size=3)),
        (pack_message_index(4, [10, 0, 20, 31]),
         mcap_records.MessageIndex(channel_id=4, records=[(10, 0), (20, 31)])),
        (pack_chunk_index(index), mcap_records.ChunkIndex(
            message_start_time=5, message_end_time=9, chunk_start_offset=100, chunk_length=200,
            message_index_offsets={1: 300, 3: 340}, message_index_length=80, compression='',
            compressed_size=150, uncompressed_size=150)),
        (pack_statistics(statistics), mcap_records.Statistics(
            message_count=7, schema_count=2, channel_count=3, attachment_count=1,
            metadata_count=4, chunk_count=2, message_start_time=5, message_end_time=99,
            channel_message_counts={2: 4, 1: 3})),
        (pack_summary_offset(Opcode.SCHEMA, 11, 12),
         mcap_records.SummaryOffset(group_opcode=3, group_start=11, group_length=12)),
        (pack_data_end(0), mcap_records.DataEnd(0)),
        (pack_metadata('rosbag2', {'a': 'b'}), mcap_records.Metadata('rosbag2', {'a': 'b'})),
        (pack_metadata_index(1, 2, 'rosbag2'), mcap_records.MetadataIndex(1, 2, 'rosbag2')),
        (pack_attachment_index(offset=1, length=2, log_time=3, create_time=4, data_size=5,
                               name='n', media_type='text/plain'),
         mcap_records.AttachmentIndex(offset=1, length=2, log_time=3, create_time=4,
                                      data_size=5, name='n', media_type='text/plain')),
    ]
    for ours, reference in pairs:
        assert ours == _mcap(reference), type(reference).__name__


def test_records_parse_back() -> None:
    """The parsers read back what the packers wrote."""
    schema = pack_schema(2, 'pkg/msg/T', 'ros2msg', b'int8 x')
    assert parse_schema(FieldReader(schema, 9, len(schema), 'schema')).data == b'int8 x'
    channel = pack_channel(3, 2, '/t', 'cdr', {'k': 'v'})
    assert parse_channel(FieldReader(channel, 9, len(channel), 'c')).metadata == {'k': 'v'}
    index = ChunkIndex(message_start_time=5, message_end_time=9, chunk_start_offset=100,
                       chunk_length=200, message_index_offsets={1: 300}, message_index_length=8,
                       compression='zstd', compressed_size=1, uncompressed_size=2)
    packed = pack_chunk_index(index)
    assert parse_chunk_index(FieldReader(packed, 9, len(packed), 'i')) == index
    statistics = Statistics(message_count=1, channel_message_counts={1: 1})
    packed = pack_statistics(statistics)
    assert parse_statistics(FieldReader(packed, 9, len(packed), 's')) == statistics


def test_a_field_past_the_record_is_a_format_error() -> None:
    """A length that points past the record's end is reported with the field's name."""
    schema = pack_schema(2, 'pkg/msg/T', 'ros2msg', b'int8 x')
    with pytest.raises(McapFormatError, match='field data runs past the end'):
        parse_schema(FieldReader(schema, 9, len(schema) - 1, 'schema'))


def test_metadata_and_attachments_written_as_mcap_writes_them(tmp_path: Path) -> None:
    """Metadata and attachments between messages: the same file as mcap's Writer."""
    ours, theirs = io.BytesIO(), io.BytesIO()
    reference = Writer(theirs, chunk_size=300, compression=CompressionType.NONE,
                       index_types=IndexType.ALL, enable_crcs=True)
    reference.start(profile='ros2', library='x')
    writer = McapWriter(ours, profile='ros2', library='x', chunk_size=300)
    assert reference.register_schema('pkg/msg/T', 'ros2msg', b'int8 x') == writer.register_schema(
        'pkg/msg/T', 'ros2msg', b'int8 x')
    assert reference.register_channel('/t', 'cdr', 1, {'k': 'v'}) == writer.register_channel(
        '/t', 'cdr', 1, {'k': 'v'})
    for index in range(40):
        reference.add_message(1, 100 - index, b'\x00\x01\x00\x00' + bytes(index), 7)
        writer.write(1, 100 - index, b'\x00\x01\x00\x00' + bytes(index), publish_time_ns=7)
        if index % 13 == 0:
            reference.add_metadata(f'm{index}', {'i': str(index)})
            writer.add_metadata(f'm{index}', {'i': str(index)})
            reference.add_attachment(create_time=1, log_time=index, name=f'a{index}',
                                     media_type='text/plain', data=b'attached')
            writer.add_attachment(create_time_ns=1, log_time_ns=index, name=f'a{index}',
                                  media_type='text/plain', data=b'attached')
    reference.finish()
    writer.finish()
    assert ours.getvalue() == theirs.getvalue()


def _reference_bag(path: Path, compression: CompressionType, *, chunked: bool = True,
                   summary: bool = True) -> list[tuple[str, int, bytes]]:
    """A bag written by mcap's Writer; the (topic, log time, data) it holds, in log-time order."""
    expected = []
    with path.open('wb') as stream:
        writer = Writer(stream, chunk_size=2000, compression=compression,
                        use_chunking=chunked, repeat_channels=summary, repeat_schemas=summary,
                        use_statistics=summary, use_summary_offsets=summary,
                        index_types=IndexType.ALL if summary else IndexType.NONE)
        writer.start(profile='ros2', library='reference')
        schema = writer.register_schema('pkg/msg/T', 'ros2msg', b'int8 x')
        channels = [writer.register_channel(f'/t{number}', 'cdr', schema) for number in (1, 2)]
        for index in range(300):
            channel = channels[index % 2]
            log_time = 1000 + (index * 7919) % 300
            data = bytes([index % 256]) * (index % 17)
            writer.add_message(channel, log_time, data, log_time)
            expected.append((f'/t{channel}', log_time, data))
        writer.finish()
    if not summary:
        cut = path.read_bytes()
        path.write_bytes(cut[:cut.rindex(b'\x0f\x04\x00\x00\x00\x00\x00\x00\x00')])
    return sorted(expected, key=lambda item: item[1])


@pytest.mark.parametrize('compression', [*CompressionType])
@pytest.mark.parametrize(('chunked', 'summary'), [(True, True), (False, True), (True, False),
                                                  (False, False)])
def test_reader_reads_what_mcap_writes(tmp_path: Path, compression: CompressionType,
                                       chunked: bool, summary: bool) -> None:
    """Compressed or not, chunked or not, with a summary or cut before it: every message."""
    path = tmp_path / 'reference.mcap'
    expected = _reference_bag(path, compression, chunked=chunked, summary=summary)
    with path.open('rb') as stream:
        mcap = McapFile(stream, str(path))
        topics = {channel.id: channel.topic for channel in mcap.channels.values()}
        got = [(topics[channel], log_time, data)
               for log_time, channel, _, _, data in mcap.messages()]
        assert (mcap.scan_note is None) == summary
    if summary:
        with path.open('rb') as stream:
            expected_order = [(channel.topic, message.log_time, message.data)
                              for _, channel, message in make_reader(stream).iter_messages(
                                  log_time_order=True)]
        assert got == expected_order
    assert sorted(got, key=lambda item: item[1]) == expected
    assert [item[1] for item in got] == sorted(item[1] for item in got)


def _zstd_frame(content_size: int, payload: bytes) -> bytes:
    """A zstd frame by hand: 8-byte content size field, one raw block holding ``payload``."""
    return (b'\x28\xb5\x2f\xfd' + bytes([0xE0]) + content_size.to_bytes(8, 'little')
            + ((len(payload) << 3) | 1).to_bytes(3, 'little') + payload)


def test_zstd_frame_claiming_a_huge_size_is_a_format_error() -> None:
    """A damaged content size (2**60) is refused; the decompressor never allocates it."""
    payload = b'hello'
    good = ChunkRecord(message_start_time=0, message_end_time=0, uncompressed_size=5,
                       uncompressed_crc=zlib.crc32(payload), compression='zstd',
                       data=_zstd_frame(5, payload))
    assert decompress(good, 'chunk') == payload
    damaged = dataclasses.replace(good, data=_zstd_frame(1 << 60, payload))
    with pytest.raises(McapFormatError, match='damaged zstd data'):
        decompress(damaged, 'chunk')


def test_compressed_data_longer_or_shorter_than_said_is_a_format_error() -> None:
    """More bytes than the chunk's size, or a frame cut short, are refused (zstd and lz4)."""
    payload = b'records' * 100
    for compression, data in (('zstd', zstandard.compress(payload)),
                              ('lz4', lz4.frame.compress(payload))):
        chunk = ChunkRecord(message_start_time=0, message_end_time=0,
                            uncompressed_size=len(payload) - 1, uncompressed_crc=0,
                            compression=compression, data=data)
        with pytest.raises(McapFormatError, match='holds more than'):
            decompress(chunk, 'chunk')
        cut = dataclasses.replace(chunk, uncompressed_size=len(payload), data=data[:-6])
        with pytest.raises(McapFormatError):
            decompress(cut, 'chunk')


def test_reader_and_writer_constants_are_the_formats() -> None:
    """The literal constants the compiled reader and writer use are mcap_format's values."""
    from tract_estimator.bag import mcap_format, mcap_reader, mcap_writer
    from tract_estimator.bag.mcap_format import MESSAGE_FIXED_SIZE, MESSAGE_HEAD, RECORD_HEAD

    reader = (mcap_reader._MESSAGE, mcap_reader._RECORD_HEAD_SIZE,
              mcap_reader._MESSAGE_FIXED_SIZE)
    writer = (mcap_writer._MESSAGE, mcap_writer._MESSAGE_FIXED_SIZE,
              mcap_writer._MESSAGE_HEAD_SIZE)
    assert reader == (Opcode.MESSAGE, RECORD_HEAD.size, MESSAGE_FIXED_SIZE)
    assert writer == (Opcode.MESSAGE, MESSAGE_FIXED_SIZE, MESSAGE_HEAD.size)
    assert mcap_writer._MESSAGE_PREFIX.size + mcap_writer._MESSAGE_TIMES.size == (
        MESSAGE_HEAD.size)
    # Where each field of a Message record lies: the sizes of MESSAGE_HEAD's leading fields.
    offsets = (mcap_format._LENGTH_AT, mcap_format._CHANNEL_ID_AT, mcap_format._SEQUENCE_AT,
               mcap_format._LOG_TIME_AT, mcap_format._PUBLISH_TIME_AT, mcap_format._DATA_AT)
    assert offsets == tuple(struct.calcsize(MESSAGE_HEAD.format[:count])
                            for count in range(2, 8))
