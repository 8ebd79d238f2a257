"""Outputs written under a temporary name, renamed when complete, never over an input."""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import IO, Any

import pytest

from tract_estimator.bag.errors import OutputError
from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.bag.output import AtomicOutput, OutputSet, atomic_output, check_output
from tract_estimator.messages.cdr import encode_engine_torque

TORQUE = 'tract_estimator_msgs/msg/EngineTorque'


def _names(folder: Path) -> list[str]:
    return sorted(entry.name for entry in folder.iterdir())


def test_atomic_output_renames_when_the_block_ends(tmp_path: Path) -> None:
    """The content is written to a hidden temporary file and renamed to the name at the end."""
    target = tmp_path / 'table.csv'
    with atomic_output(target) as temp:
        temp.write_text('a,b\n')
        assert temp.parent == tmp_path and temp.name.endswith('.partial')
        assert not target.exists()
    assert target.read_text() == 'a,b\n'
    assert _names(tmp_path) == ['table.csv']


def test_atomic_output_discards_on_an_exception(tmp_path: Path) -> None:
    """An exception in the block removes the temporary file; an existing file is untouched."""
    target = tmp_path / 'table.csv'
    target.write_text('old\n')
    with pytest.raises(KeyboardInterrupt), atomic_output(target) as temp:
        temp.write_text('half')
        raise KeyboardInterrupt
    assert target.read_text() == 'old\n'
    assert _names(tmp_path) == ['table.csv']


def test_disk_full_in_the_block_is_one_output_error(tmp_path: Path) -> None:
    """ENOSPC while writing becomes an OutputError naming the file; nothing is left."""
    target = tmp_path / 'plot.png'
    with pytest.raises(OutputError, match=r'plot\.png: cannot write: no space left'), \
            atomic_output(target):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert _names(tmp_path) == []


class _FillsUp:
    """A file that takes the first write (the MCAP header), then is full."""

    def __init__(self, file: IO[bytes]) -> None:
        self._file, self._writes = file, 0

    def write(self, data: bytes) -> int:
        self._writes += 1
        if self._writes > 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self._file.write(data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._file, name)


def test_disk_full_at_finish_of_a_bag(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """ENOSPC while the writer finishes the file: one OutputError, no file, the old one kept.

    A small bag's records stay in the open chunk until the writer finishes, so the disk that
    fills after the header fails exactly there. (The writer is an extension module in the
    compiled build, so its methods cannot be replaced; the file it writes to can.)
    """
    target = tmp_path / 'out.mcap'
    target.write_bytes(b'old result')
    real_open = Path.open

    def opening(path: Path, mode: str = 'r', *args: Any, **kwargs: Any) -> Any:
        file = real_open(path, mode, *args, **kwargs)
        return _FillsUp(file) if 'w' in mode else file

    monkeypatch.setattr(Path, 'open', opening)
    with pytest.raises(OutputError, match='no space left') as caught, \
            BagWriter(target) as writer:
        channel = writer.add_topic('/engine_torque', TORQUE, qos=OfferedQos.SENSOR_DATA)
        writer.write(channel, 1, encode_engine_torque(1, '', 1.0))
    assert str(target) in str(caught.value)
    assert target.read_bytes() == b'old result'
    assert _names(tmp_path) == ['out.mcap']


def test_read_only_directory_is_refused_before_writing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A directory that refuses new files (EROFS) is an OutputError when the output is made."""
    real_open = os.open

    def read_only(path: str | os.PathLike[str], flags: int, mode: int = 0o777) -> int:
        if flags & os.O_CREAT:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS))
        return real_open(path, flags, mode)

    monkeypatch.setattr(os, 'open', read_only)
    with pytest.raises(OutputError, match='read-only file system'):
        AtomicOutput(tmp_path / 'out.mcap')


def test_output_that_is_the_input_is_refused(tmp_path: Path) -> None:
    """The same file by another spelling, a hard link or a symbolic link is refused."""
    bag = tmp_path / 'bag.mcap'
    bag.write_bytes(b'input')
    (tmp_path / 'sub').mkdir()
    (tmp_path / 'hard.mcap').hardlink_to(bag)
    (tmp_path / 'soft.mcap').symlink_to(bag)
    for candidate in (tmp_path / 'sub' / '..' / 'bag.mcap', tmp_path / 'hard.mcap',
                      tmp_path / 'soft.mcap'):
        with pytest.raises(OutputError, match='is the input'):
            check_output(candidate, inputs=[bag])
    assert bag.read_bytes() == b'input'


def test_output_inside_an_input_directory_is_refused(tmp_path: Path) -> None:
    """A file of a bag directory, a new file in it, or in a folder below it, is refused."""
    bag = tmp_path / 'recording'
    bag.mkdir()
    (bag / 'recording_0.mcap').write_bytes(b'input')
    for candidate in (bag / 'recording_0.mcap', bag / 'out.mcap', bag / 'new' / 'out.mcap'):
        with pytest.raises(OutputError, match='input'):
            check_output(candidate, inputs=[bag])
    assert not (bag / 'new').exists()
    (tmp_path / 'elsewhere.mcap').hardlink_to(bag / 'recording_0.mcap')
    with pytest.raises(OutputError, match='is the input'):
        check_output(tmp_path / 'elsewhere.mcap', inputs=[bag])


def test_output_that_is_a_directory_is_refused(tmp_path: Path) -> None:
    """A directory is not an output file."""
    with pytest.raises(OutputError, match='is a directory'):
        check_output(tmp_path)


def test_output_set_commits_all_or_none(tmp_path: Path) -> None:
    """Outputs of one set appear together after the block, or none after an exception."""
    with pytest.raises(RuntimeError), OutputSet() as outputs:
        with atomic_output(tmp_path / 'a.csv', output_set=outputs) as temp:
            temp.write_text('a')
        raise RuntimeError('the plot failed')
    assert _names(tmp_path) == []
    with OutputSet() as outputs:
        for name in ('a.csv', 'b.csv'):
            with atomic_output(tmp_path / name, output_set=outputs) as temp:
                temp.write_text(name)
        assert not (tmp_path / 'a.csv').exists()
    assert _names(tmp_path) == ['a.csv', 'b.csv']


def test_output_set_refuses_one_file_twice(tmp_path: Path) -> None:
    """Two outputs of a run under one name (say --out and --plot) are refused."""
    (tmp_path / 'sub').mkdir()
    outputs = OutputSet()
    outputs.check(tmp_path / 'out.mcap')
    with pytest.raises(OutputError, match='the same file as the output'):
        outputs.check(tmp_path / 'sub' / '..' / 'out.mcap')
    assert _names(tmp_path) == ['sub']
