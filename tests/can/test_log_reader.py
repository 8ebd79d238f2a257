"""Reading logs: malformed lines counted and skipped in every format, unreadable logs refused."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from tract_estimator.can import CanLogError, CanLogReader

from .cars import drive_frames, read_drive, toyota, write_log


@pytest.fixture(scope='module')
def frames() -> list[can.Message]:
    """The Toyota frames of the first half second of the drive."""
    return list(drive_frames(toyota(), read_drive(seconds=0.5)))


def _read(path: Path) -> tuple[list[can.Message], CanLogReader]:
    with CanLogReader(path) as reader:
        read = list(reader.frames())
    return read, reader


def _insert(path: Path, after: dict[int, str]) -> None:
    """Insert lines into a text log: ``{line number: text}`` after that line."""
    lines = path.read_text(encoding='utf-8').splitlines(keepends=True)
    for number in sorted(after, reverse=True):
        lines.insert(number, after[number] + '\n')
    path.write_text(''.join(lines), encoding='utf-8')


@pytest.mark.parametrize('suffix', ['.log', '.asc', '.blf', '.trc'])
def test_every_format_gives_back_the_frames_written(tmp_path: Path, suffix: str,
                                                    frames: list[can.Message]) -> None:
    """Ids, data and (to the microsecond) timestamps come back in order, nothing malformed."""
    read, reader = _read(write_log(tmp_path / f'drive{suffix}', frames))
    assert reader.malformed == 0
    assert reader.frames_read == len(read) == len(frames)
    for got, want in zip(read, frames, strict=True):
        assert (got.arbitration_id, bytes(got.data)) == (want.arbitration_id, bytes(want.data))
        assert abs(got.timestamp - want.timestamp) < 2e-6


BAD_LINES = {
    '.log': {5: '(1700000000.050000) can0 2C1#00ZZ000000C00000 R', 9: 'garbage',
             12: '(not-a-time) can0 0AA#00'},
    '.asc': {8: ' 0.030000 1  2C1             Rx   d 8 00 ZZ 00 00 00 C0 00 00',
             13: ' 0.040000 1  2C1             Rx   d x 00'},
    '.trc': {22: '     99         5.000 DT  1     02C1 Rx -  8    00 ZZ 00 00 00 C0 00 00',
             30: '    100'},
}


@pytest.mark.parametrize('suffix', sorted(BAD_LINES))
def test_malformed_lines_are_counted_and_the_rest_read(tmp_path: Path, suffix: str,
                                                       frames: list[can.Message]) -> None:
    """Bad lines in a text log: each counted with its line number; every good frame read."""
    path = write_log(tmp_path / f'drive{suffix}', frames)
    _insert(path, BAD_LINES[suffix])
    read, reader = _read(path)
    assert len(read) == len(frames)
    assert reader.malformed == len(BAD_LINES[suffix])
    expected_lines = [number + 1 + index for index, number in enumerate(sorted(BAD_LINES[suffix]))]
    assert [problem.where for problem in reader.problems] == [
        f'line {number}' for number in expected_lines]


def test_asc_header_state_survives_a_bad_line(tmp_path: Path,
                                              frames: list[can.Message]) -> None:
    """After a bad line the ASC reader goes on with the same absolute start time."""
    path = write_log(tmp_path / 'drive.asc', frames)
    _insert(path, {8: ' 0.030000 1  2C1             Rx   d 8 00 ZZ'})
    read, _ = _read(path)
    assert all(abs(got.timestamp - want.timestamp) < 2e-6
               for got, want in zip(read, frames, strict=True))


def test_truncated_blf_keeps_the_frames_before_the_cut(tmp_path: Path,
                                                       frames: list[can.Message]) -> None:
    """A BLF cut short: one problem saying so, the frames up to the cut read."""
    path = write_log(tmp_path / 'drive.blf', frames)
    data = path.read_bytes()
    path.write_bytes(data[:len(data) * 2 // 3])
    read, reader = _read(path)
    assert 0 < len(read) < len(frames)
    assert reader.malformed == 1
    assert 'truncated' in str(reader.problems[0])


def test_corrupt_blf_container_ends_the_reading_with_a_problem(
        tmp_path: Path, frames: list[can.Message]) -> None:
    """Garbage inside a BLF object: counted once, what came before kept."""
    path = write_log(tmp_path / 'drive.blf', frames)
    data = bytearray(path.read_bytes())
    data[200:260] = b'\xff' * 60
    path.write_bytes(bytes(data))
    _, reader = _read(path)
    assert reader.malformed == 1
    assert 'corrupt BLF object' in str(reader.problems[0])


@pytest.mark.parametrize(('name', 'content', 'expected'), [
    pytest.param('drive.txt', b'', "unknown log format '.txt'; known: .log (candump log)",
                 id='unknown-suffix'),
    pytest.param('drive', b'', "unknown log format '(no suffix)'", id='no-suffix'),
    pytest.param('drive.blf', b'not a blf file at all, but long enough for a header' * 4,
                 'not a Vector BLF file', id='not-blf'),
    pytest.param('drive.asc', b'date Someday at noon\nbase hex  timestamps absolute\n',
                 'line 1: not a valid Vector ASC header (Incompatible datetime string',
                 id='asc-bad-date'),
])
def test_logs_that_cannot_be_opened(tmp_path: Path, name: str, content: bytes,
                                    expected: str) -> None:
    """Unknown formats and broken headers: CanLogError, one line, naming the file."""
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(CanLogError) as caught, CanLogReader(path) as reader:
        list(reader.frames())
    message = str(caught.value)
    assert message.startswith(str(path))
    assert '\n' not in message
    assert expected in message


def test_missing_log(tmp_path: Path) -> None:
    """A log that does not exist."""
    with pytest.raises(CanLogError, match='no such log file'):
        CanLogReader(tmp_path / 'drive.log')
