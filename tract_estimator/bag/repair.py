"""Rewrite a damaged or unfinished MCAP file from its readable records (``tract repair``).

The data section is read record by record from the start (the summary, if any, is ignored:
it may be the damaged part). Every complete record is kept: the schemas, channels, messages
(with their sequence numbers and times), metadata and attachments; a chunk that fails its CRC
or does not decompress is dropped whole (and reported); the scan stops at the DataEnd record,
at the first record that does not fit in the file (the partial tail of a recording cut
short), or at a damaged record outside chunks. The result is a new file with the same header
(profile, library), chunks, message indexes and a summary, written as every output is
(:mod:`tract_estimator.bag.output`): under a temporary name, renamed into place when complete.
Messages keep their file order; the summary's indexes let readers take them in log-time order.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_format import MAGIC, McapFormatError
from tract_estimator.bag.mcap_reader import (
    ChunkPlace,
    read_chunk,
    read_loose_message,
    scan_data_section,
)
from tract_estimator.bag.mcap_writer import McapWriter
from tract_estimator.bag.output import AtomicOutput

DEFAULT_CHUNK_SIZE = 256 * 1024
"""Uncompressed chunk size of the rewritten file [bytes], as the bags written here."""

REPAIRED_SUFFIX = '.repaired.mcap'
_PARTIAL_NAME = re.compile(r'^\.(?P<name>.+)\.[0-9a-f]{8}\.partial$')
"""The temporary name an output of ours had when its process was killed."""


def repaired_path(path: str | os.PathLike[str]) -> Path:
    """Where ``tract repair`` writes by default: ``x.mcap`` -> ``x.repaired.mcap``.

    The temporary file of a killed run, ``.out.mcap.<random>.partial``, gives
    ``out.repaired.mcap``.
    """
    source = Path(path)
    name = source.name
    match = _PARTIAL_NAME.match(name)
    if match:
        name = match['name']
    stem = name[:-len('.mcap')] if name.endswith('.mcap') else name
    return source.with_name(stem + REPAIRED_SUFFIX)


@dataclass(frozen=True, slots=True)
class RepairSummary:
    """What a repair kept and left out.

    Attributes:
        source: The file read.
        output: The file written.
        messages: Messages kept.
        channels: Channels kept.
        chunks_dropped: Damaged chunks left out, each with the reason.
        messages_dropped: Messages left out because their channel is not defined anywhere.
        tail_bytes: Bytes at the end left out (an incomplete or damaged record and what follows).
        complete: Whether the data section ended with its DataEnd record.
    """

    source: Path
    output: Path
    messages: int
    channels: int
    chunks_dropped: tuple[str, ...]
    messages_dropped: int
    tail_bytes: int
    complete: bool

    def format_text(self) -> str:
        """A few lines for the terminal."""
        lines = [f'{self.source}: {self.messages} messages on {self.channels} channels kept']
        if self.chunks_dropped:
            lines.append(f'  {len(self.chunks_dropped)} damaged chunks left out, the first: '
                         f'{self.chunks_dropped[0]}')
        if self.messages_dropped:
            lines.append(f'  {self.messages_dropped} messages on undefined channels left out')
        if self.tail_bytes:
            lines.append(f'  the last {self.tail_bytes} bytes left out (an incomplete or '
                         'damaged record)')
        lines.append(f'wrote {self.output}')
        return '\n'.join(lines)


def repair_bag(path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None, *,
               in_place: bool = False, chunk_size: int = DEFAULT_CHUNK_SIZE) -> RepairSummary:
    """Rewrite the MCAP file ``path`` with every readable record, a summary and indexes.

    Args:
        path: The damaged or unfinished file.
        out: Where to write; :func:`repaired_path` of ``path`` when None. It must not be
            ``path`` itself (or a link to it) unless ``in_place``.
        in_place: Replace ``path`` itself (through a temporary file: never half a file).
        chunk_size: Uncompressed chunk size of the new file [bytes].

    Returns:
        What was kept and left out.

    Raises:
        BagError: ``path`` is missing, not an MCAP file, or holds no complete record.
        OutputError: ``out`` is ``path`` (without ``in_place``) or cannot be written.
    """
    source = Path(path)
    if not source.is_file():
        raise BagError(f'{source}: no such file' if not source.exists() else
                       f'{source}: not a file (repair the .mcap files of a bag directory one '
                       'by one)')
    if in_place and out is not None:
        raise BagError(f'{source}: give an output or in_place, not both')
    target = source if in_place else Path(out) if out is not None else repaired_path(source)
    try:
        stream = source.open('rb')
    except OSError as err:
        raise BagError(f'{source}: cannot read: {err.strerror}') from err
    with stream:
        output = AtomicOutput(target, inputs=() if in_place else (source,))
        try:
            with output.temp_path.open('wb') as written:
                summary = _rewrite(stream, source, written, output.given, chunk_size)
        except OSError as err:
            output.discard()
            raise output.error(err) from err
        except McapFormatError as err:  # a chunk the scan read, unreadable on the second read
            output.discard()
            raise BagError(str(err)) from err
        except BaseException:
            output.discard()
            raise
    output.commit()
    return summary


def _rewrite(stream: IO[bytes], source: Path, written: IO[bytes], output: Path,
             chunk_size: int) -> RepairSummary:
    """Scan ``stream`` and write what it holds into ``written``."""
    size = os.fstat(stream.fileno()).st_size
    name = str(source)
    if stream.read(len(MAGIC)) != MAGIC:
        raise BagError(f'{name}: not an MCAP file (it does not start with the MCAP magic '
                       'bytes); nothing to repair')
    scan = scan_data_section(stream, size, name, lenient=True)
    if not scan.channels:
        raise BagError(f'{name}: no complete record defines a channel: nothing to repair')
    writer = McapWriter(written, profile=scan.profile, library=scan.library,
                        chunk_size=chunk_size)
    schema_ids = {schema_id: writer.register_schema(schema.name, schema.encoding, schema.data)
                  for schema_id, schema in sorted(scan.schemas.items())}
    channel_ids = {channel_id: writer.register_channel(
        channel.topic, channel.message_encoding, schema_ids.get(channel.schema_id, 0),
        channel.metadata) for channel_id, channel in sorted(scan.channels.items())}
    places: list[tuple[int, ChunkPlace | tuple[int, int]]] = [
        (place.offset, place) for place in scan.chunks]
    places.extend((offset, (offset, length)) for _, offset, length in scan.loose)
    kept = dropped = 0
    for _, place in sorted(places, key=lambda item: item[0]):
        if isinstance(place, ChunkPlace):
            messages = read_chunk(stream, size, place, name).messages
        else:
            messages = [read_loose_message(stream, place[0], place[1], name)]
        for log_time, channel_id, sequence, publish_time, data in messages:
            new_id = channel_ids.get(channel_id)
            if new_id is None:
                dropped += 1
                continue
            writer.write(new_id, log_time, data, publish_time_ns=publish_time,
                         sequence=sequence)
            kept += 1
    for metadata in scan.metadata:
        writer.add_metadata(metadata.name, metadata.metadata)
    for attachment in scan.attachments:
        writer.add_attachment(log_time_ns=attachment.log_time,
                              create_time_ns=attachment.create_time, name=attachment.name,
                              media_type=attachment.media_type, data=attachment.data)
    writer.finish()
    return RepairSummary(source=source, output=output, messages=kept,
                         channels=len(channel_ids), chunks_dropped=tuple(scan.dropped_chunks),
                         messages_dropped=dropped,
                         tail_bytes=0 if scan.complete else size - scan.end,
                         complete=scan.complete)
