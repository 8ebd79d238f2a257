"""Which bags a fleet run replays with which parameter file: paths, globs, folders, manifests.

A bag is named on the command line by a path, a glob or a folder, or by a row of a manifest.
Each becomes a :class:`BagJob` keyed by the bag path *as given* and the parameter file *as
given*: the key of its rows in the tables and of ``--resume``.

- A file is one bag (``.mcap`` or not: a foreign file is an error row, not skipped).
- A folder holding ``metadata.yaml`` is one rosbag2 bag; any other folder is searched, depth
  first in name order, for rosbag2 folders and ``*.mcap`` files outside them.
- A glob (``*``, ``?``, ``[``; ``**`` spans folders) is expanded in name order, each match
  as above.
- A path that does not exist, a glob that matches nothing, a folder without bags: one error
  row each, so that a typo shows in the tables instead of vanishing.

Paths may be fsspec URLs (``file://``, or any protocol whose fsspec implementation is installed
on the client and the workers, such as ``s3://`` with ``s3fs``): they are listed and globbed
through fsspec, and a worker copies a remote bag to a local temporary file before it replays
it (:mod:`tract_estimator.fleet.storage`).
"""

from __future__ import annotations

import csv
import glob
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from tract_estimator.fleet.errors import FleetError
from tract_estimator.fleet.storage import filesystem, is_url

ROSBAG2_METADATA = 'metadata.yaml'
"""The file that makes a folder a rosbag2 bag."""
MANIFEST_BAG = 'bag'
MANIFEST_PARAMS = 'params'
MANIFEST_VEHICLE = 'vehicle'
_GLOB_CHARACTERS = frozenset('*?[')


@dataclass(frozen=True, slots=True)
class BagJob:
    """One bag to replay with one parameter file.

    Attributes:
        bag: The bag as given (command line, folder or glob expansion, manifest cell).
        params: The parameter file as given.
        bag_path: Where the bag is read: ``bag``, or for a manifest ``bag`` taken from the
            manifest's folder; a local path or an fsspec URL.
        params_path: Where the parameter file is read, likewise.
        vehicle: The manifest's ``vehicle`` cell ('' without one).
        extra: The manifest's other cells, by column, in the manifest's column order.
        error: Why the bag cannot be replayed, found before any replay (a path that does not
            exist, a glob without matches); '' otherwise.
    """

    bag: str
    params: str
    bag_path: str
    params_path: str
    vehicle: str = ''
    extra: tuple[tuple[str, str], ...] = ()
    error: str = ''

    @property
    def key(self) -> tuple[str, str]:
        """The job's identity in the tables: bag and parameter file as given."""
        return (self.bag, self.params)


def _has_glob(text: str) -> bool:
    return any(character in _GLOB_CHARACTERS for character in text)


def _join(folder: str, name: str) -> str:
    """``name`` under ``folder`` as a caller wrote it (``''`` and ``.`` add nothing)."""
    if folder in ('', '.', './'):
        return name
    return f'{folder.rstrip("/")}/{name}'


def _local_bags(path: str) -> Iterator[str]:
    """The bags of a local folder, depth first in name order, spelled from ``path``."""
    try:
        entries = sorted(os.scandir(path), key=lambda entry: entry.name)
    except OSError:
        return
    for entry in entries:
        spelled = _join(path, entry.name)
        if entry.is_dir():
            if os.path.isfile(os.path.join(entry.path, ROSBAG2_METADATA)):
                yield spelled
            else:
                yield from _local_bags(spelled)
        elif entry.name.endswith('.mcap'):
            yield spelled


def _local(argument: str) -> Iterator[tuple[str, str]]:
    """``(bag, error)`` for a local path, folder or glob."""
    if _has_glob(argument):
        matches = sorted(glob.glob(argument, recursive=True))
        if not matches:
            yield argument, f'{argument}: the pattern matches no file'
        for match in matches:
            if os.path.isdir(match) and not os.path.isfile(
                    os.path.join(match, ROSBAG2_METADATA)):
                yield from _folder(match)
            else:
                yield match, ''
        return
    if os.path.isdir(argument) and not os.path.isfile(os.path.join(argument,
                                                                   ROSBAG2_METADATA)):
        yield from _folder(argument)
        return
    yield argument, ''  # a file, a rosbag2 folder, or a missing path the replay reports


def _folder(path: str) -> Iterator[tuple[str, str]]:
    found = False
    for bag in _local_bags(path):
        found = True
        yield bag, ''
    if not found:
        yield path, f'{path}: no bags in this folder (no *.mcap files, no rosbag2 folders)'


def _remote(argument: str) -> Iterator[tuple[str, str]]:
    """``(bag, error)`` for an fsspec URL, folder URL or glob URL."""
    fs, path = filesystem(argument)
    if _has_glob(path):
        matches = sorted(str(match) for match in fs.glob(path))
        if not matches:
            yield argument, f'{argument}: the pattern matches no file'
        for match in matches:
            yield from _remote_entry(fs, match)
        return
    yield from _remote_entry(fs, path, given=argument)


def _remote_entry(fs: object, path: str, *, given: str | None = None,
                  ) -> Iterator[tuple[str, str]]:
    from fsspec import AbstractFileSystem

    assert isinstance(fs, AbstractFileSystem)
    spelled = given if given is not None else fs.unstrip_protocol(path)
    if not fs.isdir(path) or fs.isfile(f'{path.rstrip("/")}/{ROSBAG2_METADATA}'):
        yield spelled, ''
        return
    folders = set()
    files = []
    for found in sorted(str(item) for item in fs.find(path)):
        head, name = found.rsplit('/', 1)
        if name == ROSBAG2_METADATA:
            folders.add(head)
        elif name.endswith('.mcap'):
            files.append(found)
    bags = sorted(folders | {found for found in files
                             if not any(found.startswith(f'{folder}/') for folder in folders)})
    if not bags:
        yield spelled, f'{spelled}: no bags in this folder (no *.mcap files, no rosbag2 folders)'
    for bag in bags:
        yield fs.unstrip_protocol(bag), ''


def expand(arguments: Sequence[str]) -> Iterator[tuple[str, str]]:
    """Each bag the arguments name, in order, as ``(bag as given, error)``.

    Raises:
        FleetError: A URL's protocol has no fsspec implementation installed.
    """
    for argument in arguments:
        yield from (_remote(argument) if is_url(argument) else _local(argument))


def jobs_from_arguments(arguments: Sequence[str], params: str) -> list[BagJob]:
    """One job per bag the arguments name, all with the parameter file ``params``.

    A bag named twice is replayed once.
    """
    jobs: dict[tuple[str, str], BagJob] = {}
    for bag, error in expand(arguments):
        job = BagJob(bag=bag, params=params, bag_path=bag, params_path=params, error=error)
        jobs.setdefault(job.key, job)
    return list(jobs.values())


def _resolve(folder: str, path: str) -> str:
    """A manifest cell taken from the manifest's folder (absolute paths and URLs as they are)."""
    if is_url(path) or os.path.isabs(path) or not folder:
        return path
    if is_url(folder):
        return f'{folder.rstrip("/")}/{path}'
    return os.path.join(folder, path)


def _manifest_rows(path: str) -> tuple[list[str], list[dict[str, str]]]:
    """The columns and rows of a CSV or YAML manifest."""
    from tract_estimator.fleet.storage import read_text

    try:
        text = read_text(path)
    except (OSError, UnicodeDecodeError) as err:
        raise FleetError(f'{path}: cannot read the manifest: {err}') from err
    if path.endswith(('.yaml', '.yml')):
        try:
            document = yaml.safe_load(text)
        except yaml.YAMLError as err:
            problem = str(err).replace('\n', ' ')
            raise FleetError(f'{path}: not a YAML manifest: {problem}') from err
        if isinstance(document, dict):
            document = document.get('bags')
        if not isinstance(document, list) or not all(isinstance(row, dict)
                                                     for row in document):
            raise FleetError(f'{path}: a YAML manifest is a list of mappings (or a mapping '
                             'with such a list under "bags"), each with "bag" and "params"')
        columns: list[str] = []
        for row in document:
            columns.extend(str(name) for name in row if str(name) not in columns)
        rows = [{str(name): '' if value is None else str(value) for name, value in row.items()}
                for row in document]
        return columns, rows
    reader = csv.DictReader(text.splitlines())
    columns = [name.strip() for name in reader.fieldnames or ()]
    rows = []
    for row in reader:
        if None in row:
            raise FleetError(f'{path}: line {reader.line_num}: more cells than the '
                             f'{len(columns)} columns of the header')
        rows.append({name.strip(): (value or '').strip() for name, value in row.items()})
    return columns, rows


def jobs_from_manifest(path: str, *, reserved: frozenset[str] = frozenset()) -> list[BagJob]:
    """One job per row of a manifest: a CSV file (header row) or a YAML list.

    The columns ``bag`` and ``params`` are required, ``vehicle`` is optional, and any other
    column is kept as it is (tags, a driver, a route). Relative paths are taken from the
    manifest's folder. A row whose bag and parameter file repeat an earlier row's is dropped.

    Args:
        path: The manifest (local path or URL).
        reserved: Column names the tables use; a manifest column of such a name is refused.

    Raises:
        FleetError: The manifest cannot be read, lacks a column, has an empty cell in ``bag``
            or ``params``, or a column with a reserved name.
    """
    columns, rows = _manifest_rows(path)
    missing = [name for name in (MANIFEST_BAG, MANIFEST_PARAMS) if name not in columns]
    if missing:
        raise FleetError(f'{path}: the manifest has no column {" or ".join(missing)} '
                         f'(its columns: {", ".join(columns) or "none"})')
    clashes = sorted(set(columns) & reserved - {MANIFEST_BAG, MANIFEST_PARAMS, MANIFEST_VEHICLE})
    if clashes:
        raise FleetError(f'{path}: manifest column {clashes[0]!r} is a column of the tables; '
                         'rename it')
    folder = path.rsplit('/', 1)[0] if is_url(path) else os.path.dirname(path)
    extra_columns = [name for name in columns
                     if name not in (MANIFEST_BAG, MANIFEST_PARAMS, MANIFEST_VEHICLE)]
    jobs: dict[tuple[str, str], BagJob] = {}
    for number, row in enumerate(rows, start=1):
        bag, params = row.get(MANIFEST_BAG, ''), row.get(MANIFEST_PARAMS, '')
        if not bag or not params:
            empty = MANIFEST_BAG if not bag else MANIFEST_PARAMS
            raise FleetError(f'{path}: row {number}: the {empty} cell is empty')
        job = BagJob(bag=bag, params=params, bag_path=_resolve(folder, bag),
                     params_path=_resolve(folder, params), vehicle=row.get(MANIFEST_VEHICLE, ''),
                     extra=tuple((name, row.get(name, '')) for name in extra_columns))
        jobs.setdefault(job.key, job)
    return list(jobs.values())


def output_names(jobs: Sequence[BagJob]) -> dict[tuple[str, str], str]:
    """A distinct relative output path (``.mcap``) for each job, for ``--out-dir``.

    The bag path as given is mirrored under the output folder: ``runs/a.mcap`` becomes
    ``runs/a.mcap``, a rosbag2 folder ``runs/b`` becomes ``runs/b.mcap``, a URL loses its
    protocol, ``..`` becomes ``__`` and a leading ``/`` is dropped. Where two jobs would share a
    name (one bag with two parameter files, say), the parameter file's stem is added
    (``a--wet.mcap``), and then a number.
    """
    names: dict[tuple[str, str], str] = {}
    taken: set[str] = set()
    for job in jobs:
        spelled = job.bag.split('://', 1)[-1]
        parts = ['__' if part == '..' else part for part in spelled.split('/')
                 if part not in ('', '.')]
        base = '/'.join(parts) or 'bag'
        stem = base[:-len('.mcap')] if base.endswith('.mcap') else base
        candidate = f'{stem}.mcap'
        if candidate in taken:
            params_stem = Path(job.params.split('://', 1)[-1]).stem
            candidate = f'{stem}--{params_stem}.mcap'
            number = 2
            while candidate in taken:
                candidate = f'{stem}--{params_stem}-{number}.mcap'
                number += 1
        taken.add(candidate)
        names[job.key] = candidate
    return names
