"""Reading CAN logs with python-can's readers, counting what cannot be read instead of stopping.

Formats, by suffix: candump ``.log`` (``candump -L``), Vector ``.asc`` and ``.blf``, PEAK
``.trc``. python-can's readers stop at the first line they cannot parse; here such a line is
counted as malformed and reading goes on with the next line, keeping what the reader learnt
from the header (number base, start time). A line the reader skips with a warning (a TRC line
it cannot split, an ASC line whose DLC and data disagree) counts as malformed too. A BLF file is
binary: a corrupt object ends the reading there, and a file shorter than its header says (cut
short) keeps the frames up to the cut; either counts as one malformed record.

Timestamps are absolute wherever the format has a start time (ASC's trigger block, BLF's
header, TRC's ``$STARTTIME``; candump logs are absolute already); :data:`TIMESTAMP_RESOLUTION_S`
says how exactly each format keeps them.
"""

from __future__ import annotations

import copy
import logging
import os
import struct
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Self

import can
from can.io.blf import BLFParseError
from can.io.generic import TextIOMessageReader

from tract_estimator.can.database import one_line
from tract_estimator.can.errors import CanLogError

LOG_FORMATS: dict[str, str] = {
    '.log': 'candump log',
    '.asc': 'Vector ASC',
    '.blf': 'Vector BLF',
    '.trc': 'PEAK TRC',
}
"""Suffix -> format name of the logs that can be read."""

TIMESTAMP_RESOLUTION_S: dict[str, float] = {
    '.log': 1e-6,
    '.asc': 1e-3,
    '.blf': 1e-5,
    '.trc': 1e-6,
}
"""Worst-case error of an absolute frame time as each format stores it [s]. An ASC file holds
its start to the millisecond and every frame relative to the (exact) first one; a BLF file its
start to the millisecond and every frame relative to that start, in 10 us or 1 ns steps
(python-can writes ns). Times relative to the first frame are kept to 1 us in all four."""

MAX_PROBLEMS_KEPT = 10
"""How many malformed lines are described individually; all are counted."""

_TEXT_READERS: dict[str, tuple[type[TextIOMessageReader], dict[str, Any]]] = {
    '.log': (can.CanutilsLogReader, {}),
    '.asc': (can.ASCReader, {'relative_timestamp': False}),
    '.trc': (can.TRCReader, {}),
}
_LINE_ERRORS = (ValueError, IndexError, KeyError, TypeError, AttributeError, OverflowError)
"""What python-can's text readers raise on a line they cannot parse."""
_BLF_ERRORS = (BLFParseError, struct.error, zlib.error, ValueError, IndexError, EOFError)


@dataclass(frozen=True, slots=True)
class LogProblem:
    """One line (text logs) or record (BLF) that could not be read.

    Attributes:
        where: ``line 17`` or ``byte 4096``.
        detail: What went wrong, one line.
    """

    where: str
    detail: str

    def __str__(self) -> str:
        """``line 17: detail``."""
        return f'{self.where}: {self.detail}'


class _Lines:
    """The lines of an open text file, handed to a python-can reader, with their numbers.

    The reader calls ``close()`` when it reaches the end; the file stays open until the
    :class:`CanLogReader` closes it, so that a reader resumed after a bad line can go on.
    """

    def __init__(self, file: IO[str]) -> None:
        self._file = file
        self.line_number = 0
        self.chars_read = 0
        self.closed = False

    def __iter__(self) -> Self:
        return self

    def __next__(self) -> str:
        line = next(self._file)
        self.line_number += 1
        self.chars_read += len(line)
        return line

    def close(self) -> None:
        """Leave the file open: see the class docstring."""


class _WarningCounter(logging.Handler):
    """Collects python-can's warnings about lines it skipped while a log is read."""

    def __init__(self, on_warning: Callable[[str], None]) -> None:
        super().__init__(level=logging.WARNING)
        self._on_warning = on_warning

    def emit(self, record: logging.LogRecord) -> None:
        self._on_warning(record.getMessage())


class CanLogReader:
    """The frames of one CAN log, in file order, with the problems met on the way.

    Use as a context manager. Opening checks the suffix and, for BLF, the file header.

    Args:
        path: The log file.

    Raises:
        CanLogError: The file is missing or unreadable, its suffix is not a known format, or
            (BLF) it is not a BLF file.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        """Open the log."""
        self.path = Path(path)
        self.suffix = self.path.suffix.lower()
        if self.suffix not in LOG_FORMATS:
            known = ', '.join(f'{suffix} ({name})' for suffix, name in LOG_FORMATS.items())
            raise CanLogError(f'{self.path}: unknown log format {self.suffix or "(no suffix)"!r}; '
                              f'known: {known}')
        if not self.path.is_file():
            raise CanLogError(f'{self.path}: no such log file')
        self.format_name = LOG_FORMATS[self.suffix]
        self.malformed = 0
        self.problems: list[LogProblem] = []
        self.frames_read = 0
        try:
            self._size = max(self.path.stat().st_size, 1)
            if self.suffix == '.blf':
                self._binary: IO[bytes] | None = self.path.open('rb')
                self._text: IO[str] | None = None
            else:
                self._binary = None
                self._text = self.path.open('r', encoding='utf-8', errors='replace')
        except OSError as err:
            raise CanLogError(f'{self.path}: cannot read the log: {err.strerror}') from err
        self._lines: _Lines | None = None
        self._blf: can.BLFReader | None = None
        if self._binary is not None:
            try:
                self._blf = can.BLFReader(self._binary)
            except (*_BLF_ERRORS, OSError) as err:
                self.close()
                raise CanLogError(f'{self.path}: not a Vector BLF file '
                                  f'({one_line(err) or type(err).__name__})') from err

    def __enter__(self) -> Self:
        """Return the reader."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Close the file."""
        self.close()

    def close(self) -> None:
        """Close the file."""
        for file in (self._text, self._binary):
            if file is not None:
                file.close()

    def fraction_read(self) -> float:
        """How much of the file has been read, 0..1 (approximate for text logs)."""
        if self._lines is not None:
            return min(1.0, self._lines.chars_read / self._size)
        if self._binary is not None and not self._binary.closed:
            return min(1.0, self._binary.tell() / self._size)
        return 0.0

    def _problem(self, where: str, detail: str) -> None:
        self.malformed += 1
        if len(self.problems) < MAX_PROBLEMS_KEPT:
            self.problems.append(LogProblem(where, detail))

    def frames(self) -> Iterator[can.Message]:
        """Every frame python-can reads from the log, in file order.

        Raises:
            CanLogError: A text log's header cannot be parsed (an ASC date or a TRC start time
                that is not one), or the file cannot be read any further.
        """
        handler = _WarningCounter(self._on_reader_warning)
        can_logger = logging.getLogger('can.io')
        can_logger.addHandler(handler)
        propagate, can_logger.propagate = can_logger.propagate, False
        try:
            source = self._blf_frames() if self._blf is not None else self._text_frames()
            for frame in source:
                self.frames_read += 1
                yield frame
        except OSError as err:
            raise CanLogError(f'{self.path}: cannot read the log: {err.strerror}') from err
        finally:
            can_logger.removeHandler(handler)
            can_logger.propagate = propagate

    def _on_reader_warning(self, text: str) -> None:
        where = f'line {self._lines.line_number}' if self._lines is not None else 'record'
        self._problem(where, one_line(text))

    def _text_frames(self) -> Iterator[can.Message]:
        assert self._text is not None
        reader_type, options = _TEXT_READERS[self.suffix]
        lines = self._lines = _Lines(self._text)
        reader = reader_type(lines, **options)  # type: ignore[arg-type]
        extract_header = getattr(reader, '_extract_header', None)
        if extract_header is not None:
            # The header is parsed once, here: a reader resumed after a bad line must not read
            # the following lines as a header (python-can 4.6's ASC and TRC readers).
            try:
                first_line = extract_header()
            except _LINE_ERRORS as err:
                raise CanLogError(f'{self.path}: line {lines.line_number}: not a valid '
                                  f'{self.format_name} header ({one_line(err)})') from err
            pending = [first_line]

            def header_once() -> object:
                return pending.pop() if pending else None

            reader.__dict__['_extract_header'] = header_once
        while True:
            iterator = iter(reader)
            try:
                yield from iterator
            except _LINE_ERRORS as err:
                self._problem(f'line {lines.line_number}',
                              f'malformed ({one_line(err) or type(err).__name__})')
                # The generator is finished; a copy of the reader (same header state, same
                # position in the file) goes on with the next line.
                reader = copy.copy(reader)
                continue
            return

    def _blf_frames(self) -> Iterator[can.Message]:
        assert self._blf is not None and self._binary is not None
        try:
            yield from self._blf
        except _BLF_ERRORS as err:
            self._problem(f'byte {self._binary.tell()}',
                          f'corrupt BLF object; the rest of the file is skipped '
                          f'({one_line(err) or type(err).__name__})')
            return
        # python-can reads a file cut short without complaint (zlib returns what it can):
        # the size the header records tells.
        expected = int(getattr(self._blf, 'file_size', 0) or 0)
        actual = self.path.stat().st_size
        if expected > actual:
            self._problem(f'byte {actual}', f'truncated: the BLF header says {expected} bytes; '
                                            'the frames after the end are lost')
