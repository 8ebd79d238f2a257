"""Loading a CAN database (DBC) with cantools, with one-line errors."""

from __future__ import annotations

import os
from pathlib import Path

import cantools
from cantools.database.can import Database
from cantools.database.errors import UnsupportedDatabaseFormatError

from tract_estimator.can.errors import CanMapError

_MAX_DETAIL_CHARS = 200
"""Longest detail quoted from a library's error: a binary file can make cantools quote pages."""


def one_line(text: object) -> str:
    """``text`` on one line: lines joined, unprintable characters as ``?``, at most 200 chars."""
    joined = ' '.join(str(text).split())
    printable = ''.join(char if char.isprintable() else '?' for char in joined)
    if len(printable) > _MAX_DETAIL_CHARS:
        return printable[:_MAX_DETAIL_CHARS - 3] + '...'
    return printable


def load_database(path: str | os.PathLike[str]) -> Database:
    """Read a CAN database: a ``.dbc`` file, or any other format cantools reads by suffix.

    Loaded non-strictly: production DBCs often define overlapping signals (multiplexed or
    reserved ones), which cantools' strict mode refuses although they decode fine.

    Raises:
        CanMapError: The file is missing, unreadable, not a CAN database, or defines no frame.
    """
    file = Path(path)
    if not file.is_file():
        raise CanMapError(f'{file}: no such DBC file')
    try:
        database = cantools.database.load_file(file, strict=False)
    except OSError as err:
        raise CanMapError(f'{file}: cannot read the DBC: {err.strerror}') from err
    except (UnsupportedDatabaseFormatError, ValueError, KeyError,
            IndexError, TypeError, UnicodeDecodeError) as err:
        raise CanMapError(f'{file}: not a CAN database cantools can read: '
                          f'{one_line(err) or type(err).__name__}') from err
    if not isinstance(database, Database):
        raise CanMapError(f'{file}: a diagnostics database, not a CAN database (DBC)')
    if not database.messages:
        raise CanMapError(f'{file}: a CAN database without any frame (BO_)')
    return database
