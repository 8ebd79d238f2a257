"""Where bags and parameter files live: local paths, or fsspec URLs.

A local path is used as it is. A URL (``PROTOCOL://...``) goes through fsspec: listed and
globbed by :mod:`tract_estimator.fleet.sources`, and read here. ``file://`` URLs are local files
and are read in place; for any other protocol the replay needs a real file (the MCAP reader
seeks), so :func:`local_copy` copies the bag to a temporary file first and removes it after.
Which protocols work is whatever fsspec implementation is installed where the bag is read
(``s3fs`` for ``s3://``, ``gcsfs`` for ``gs://``; none is in ``requirements.txt``, which gives
``file://`` and fsspec's built-in ones).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from tract_estimator.fleet.errors import FleetError

if TYPE_CHECKING:
    from fsspec import AbstractFileSystem

_URL = re.compile(r'^[A-Za-z][A-Za-z0-9+.-]*://')


def is_url(text: str) -> bool:
    """Whether ``text`` is a URL (``PROTOCOL://...``) rather than a local path."""
    return bool(_URL.match(text))


def filesystem(url: str) -> tuple[AbstractFileSystem, str]:
    """The fsspec file system of ``url`` and the path within it.

    Raises:
        FleetError: No fsspec implementation of the protocol is installed.
    """
    import fsspec.core

    try:
        fs, path = fsspec.core.url_to_fs(url)
    except (ImportError, ValueError) as err:
        raise FleetError(f'{url}: cannot open this URL: {err}') from err
    return fs, str(path)


def _is_local(fs: AbstractFileSystem) -> bool:
    from fsspec.implementations.local import LocalFileSystem

    return isinstance(fs, LocalFileSystem)


def read_text(path: str) -> str:
    """The text of a local file or URL (UTF-8)."""
    if not is_url(path):
        return Path(path).read_text(encoding='utf-8')
    fs, inner = filesystem(path)
    with fs.open(inner, 'rb') as stream:
        data: bytes = stream.read()
    return data.decode('utf-8')


@contextlib.contextmanager
def local_copy(path: str) -> Iterator[Path]:
    """A local file or folder holding ``path``'s content, for the duration of the block.

    Local paths and ``file://`` URLs are given as they are; anything else is copied into a
    temporary folder (a rosbag2 folder with its files) and removed when the block ends.

    Raises:
        FileNotFoundError: A URL that names nothing.
        FleetError: No fsspec implementation of the protocol is installed.
    """
    if not is_url(path):
        yield Path(path)
        return
    fs, inner = filesystem(path)
    if _is_local(fs):
        yield Path(inner)
        return
    if not fs.exists(inner):
        raise FileNotFoundError(f'{path}: no such file')
    folder = tempfile.mkdtemp(prefix='tract-fleet-')
    try:
        target = os.path.join(folder, inner.rstrip('/').rsplit('/', 1)[-1] or 'bag')
        fs.get(inner, target, recursive=fs.isdir(inner))
        yield Path(target)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
