"""Output files that appear whole or not at all, and never in place of an input.

Every file the tools write (replay bags, CSV files, plots, simulator and prototype bags) goes
through :class:`AtomicOutput`: it is written under a temporary name in its own directory,
``.NAME.<random>.partial``, and renamed to ``NAME`` only once it is complete, so

- a run that fails, or is interrupted by an exception (KeyboardInterrupt included), leaves no
  file under the final name and does not touch an existing file of that name;
- a reader of ``NAME`` sees the old file or the new one, never half of one (the rename is
  atomic on POSIX file systems);
- only a process killed outright (SIGKILL, power loss) leaves its ``.partial`` file behind: a
  bag of that kind can be read (by a linear scan) and rewritten with ``tract repair``.

Before anything is written, :func:`check_output` refuses an output that *is* one of the inputs
(compared by device and inode, so hard links, symbolic links and other spellings of the same
path are caught) or lies inside an input bag directory, and creates the output's parent
directories, so that "a file where a directory should be", "read-only" and "no such directory"
are reported at once, in one line naming the path.

The rename makes the data reach the file system's name space atomically; it does not call
``fsync``, so it is not a promise about a power cut (the replay's speed matters more here, and
ext4 flushes a file renamed over another before the rename is committed).
"""

from __future__ import annotations

import errno
import os
import secrets
from collections.abc import Iterable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Self

from tract_estimator.bag.errors import OutputError

PARTIAL_SUFFIX = '.partial'
"""Ending of the temporary file an output is written to before it is renamed into place."""

_FileId = tuple[int, int]
"""Device and inode of a file: its identity, whatever path leads to it."""
_OutputKey = tuple[int, int, str] | Path
"""An output by its directory's identity and its name (its path while that does not exist)."""


def _identity(path: Path) -> _FileId | None:
    try:
        status = path.stat()
    except OSError:
        return None
    return status.st_dev, status.st_ino


@dataclass(frozen=True, slots=True)
class _Inputs:
    """The inputs an output must not be or lie in, by identity.

    Attributes:
        files: Each input file, and each file directly inside an input directory, by path.
        directories: Each input directory, by identity, with its path for messages.
    """

    files: dict[_FileId, Path]
    directories: dict[_FileId, Path]


def _inputs(paths: Iterable[str | os.PathLike[str]]) -> _Inputs:
    files: dict[_FileId, Path] = {}
    directories: dict[_FileId, Path] = {}
    for entry in paths:
        path = Path(entry)
        identity = _identity(path)
        if identity is None:
            continue
        if path.is_dir():
            directories[identity] = path
            with suppress(OSError), os.scandir(path) as scan:
                for item in scan:
                    if item.is_file():
                        status = item.stat()
                        files[(status.st_dev, status.st_ino)] = Path(item.path)
        else:
            files[identity] = path
    return _Inputs(files=files, directories=directories)


def _describe(err: OSError) -> str:
    if err.errno == errno.ENOSPC:
        return 'no space left on the device'
    if err.errno == errno.EROFS:
        return 'read-only file system'
    return (err.strerror or type(err).__name__).lower()


def check_output(path: str | os.PathLike[str], *,
                 inputs: Iterable[str | os.PathLike[str]] = ()) -> Path:
    """Check that ``path`` may be written as an output; create its parent directories.

    A symbolic link at ``path`` is followed (the file it points to is replaced), as opening it
    for writing would.

    Args:
        path: The output file.
        inputs: Input files and bag directories that the output must not overwrite or lie in.

    Returns:
        The file that will be written (``path`` with a final symbolic link resolved).

    Raises:
        OutputError: ``path`` is a directory, is one of the inputs (the same file by device and
            inode), lies inside an input directory, or its directory cannot be created.
    """
    given = Path(path)
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    if target.is_dir():
        raise OutputError(f'{given}: is a directory, not a file to write')
    protected = _inputs(inputs)
    identity = _identity(target)
    if identity is not None and identity in protected.files:
        raise OutputError(f'{given}: is the input {protected.files[identity]} (the same file); '
                          'writing it would destroy the input: choose another output')
    existing = target.parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    for folder in (Path(os.path.realpath(existing)), *Path(os.path.realpath(existing)).parents):
        folder_identity = _identity(folder)
        if folder_identity is not None and folder_identity in protected.directories:
            raise OutputError(f'{given}: is inside the input bag directory '
                              f'{protected.directories[folder_identity]}: choose an output '
                              'outside it')
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as err:
        raise OutputError(f'{given}: cannot create its directory {target.parent}: a file '
                          'is in the way') from err
    except OSError as err:
        raise OutputError(f'{given}: cannot create its directory {target.parent}: '
                          f'{_describe(err)}') from err
    return target


class AtomicOutput:
    """One output file, written under a temporary name and renamed into place when complete.

    The temporary file exists (empty) from construction on, so that a directory one cannot
    write is found before any work is done. Write :attr:`temp_path` (close it again), then
    :meth:`commit`; or :meth:`discard`. As a context manager it commits when the block ends
    normally and discards on any exception.

    Args:
        path: The output file.
        inputs: Input files and directories the output must not be or lie in.

    Raises:
        OutputError: See :func:`check_output`; or the temporary file cannot be created.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 inputs: Iterable[str | os.PathLike[str]] = ()) -> None:
        """Check ``path`` and create the temporary file next to it."""
        self.given = Path(path)
        """The path as the caller named it, for messages."""
        self.path = check_output(path, inputs=inputs)
        """The file that :meth:`commit` replaces."""
        self.temp_path = self._create_temp()
        """Where to write the contents."""
        self.committed = False

    def _create_temp(self) -> Path:
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, 'O_CLOEXEC', 0)
        while True:
            candidate = self.path.with_name(
                f'.{self.path.name}.{secrets.token_hex(4)}{PARTIAL_SUFFIX}')
            try:
                os.close(os.open(candidate, flags, 0o666))
            except FileExistsError:
                continue
            except OSError as err:
                raise OutputError(f'{self.given}: cannot write in {self.path.parent}: '
                                  f'{_describe(err)}') from err
            return candidate

    def commit(self) -> Path:
        """Rename the temporary file to the output's name; return that path.

        Raises:
            OutputError: The rename failed (the temporary file is removed).
        """
        if not self.committed:
            try:
                os.replace(self.temp_path, self.path)
            except OSError as err:
                self.discard()
                raise OutputError(f'{self.given}: cannot write: {_describe(err)}') from err
            self.committed = True
        return self.path

    def discard(self) -> None:
        """Remove the temporary file (an output not committed is left as it was)."""
        if not self.committed:
            with suppress(FileNotFoundError):
                self.temp_path.unlink()

    def error(self, err: OSError) -> OutputError:
        """The one-line error for a failure to write the contents (ENOSPC, EIO ...)."""
        return OutputError(f'{self.given}: cannot write: {_describe(err)}')

    def __enter__(self) -> Self:
        """Return the output."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Commit after a normal end of the block, discard after an exception."""
        if exc is None:
            self.commit()
        else:
            self.discard()


class OutputSet:
    """Outputs that are renamed into place together, once the whole run has succeeded.

    A run that writes a bag, CSV files and a plot stages each in the set; leaving the ``with``
    block normally commits them all (in the order staged), an exception discards them all, so a
    run that fails half way leaves none of them. :meth:`check` each output before the run, so
    that a bad one is reported before any work; two outputs of one name are refused.

    Args:
        inputs: Input files and directories no output may be or lie in.
    """

    def __init__(self, *, inputs: Iterable[str | os.PathLike[str]] = ()) -> None:
        """An empty set guarding ``inputs``."""
        self.inputs = [Path(entry) for entry in inputs]
        self._staged: list[AtomicOutput] = []
        self._checked: dict[_OutputKey, Path] = {}
        self._staged_keys: dict[_OutputKey, Path] = {}

    @staticmethod
    def _key(target: Path) -> _OutputKey:
        parent = _identity(target.parent)
        return (*parent, target.name) if parent is not None else target

    def check(self, path: str | os.PathLike[str]) -> Path:
        """Check an output before the run (see :func:`check_output`) and that it can be written.

        Each output is checked once; a second output of the same name is refused.

        Raises:
            OutputError: The output is refused, its directory cannot be written, or another
                output of the set has the same name.
        """
        probe = AtomicOutput(path, inputs=self.inputs)
        probe.discard()
        key = self._key(probe.path)
        if key in self._checked:
            raise OutputError(f'{probe.given}: the same file as the output '
                              f'{self._checked[key]}; give each output its own name')
        self._checked[key] = probe.given
        return probe.path

    def check_directory(self, directory: str | os.PathLike[str]) -> Path:
        """Check a directory outputs will go into: create it, and check it can be written.

        Raises:
            OutputError: The directory cannot be created or written, or is an input.
        """
        folder = Path(directory)
        if folder.exists() and not folder.is_dir():
            raise OutputError(f'{folder}: is a file, not a directory for the outputs')
        probe = AtomicOutput(folder / '.tract-probe', inputs=self.inputs)
        probe.discard()
        return folder

    def stage(self, path: str | os.PathLike[str]) -> AtomicOutput:
        """A new output of the set; committed or discarded with it.

        Raises:
            OutputError: See :class:`AtomicOutput`; or an output of that name is staged already.
        """
        output = AtomicOutput(path, inputs=self.inputs)
        key = self._key(output.path)
        if key in self._staged_keys:
            output.discard()
            raise OutputError(f'{output.given}: the same file as the output '
                              f'{self._staged_keys[key]}; give each output its own name')
        self._staged_keys[key] = output.given
        self._staged.append(output)
        return output

    def commit(self) -> None:
        """Rename every staged output into place.

        Raises:
            OutputError: A rename failed; the outputs not yet renamed are removed.
        """
        try:
            for output in self._staged:
                output.commit()
        except OutputError:
            self.discard()
            raise

    def discard(self) -> None:
        """Remove every staged output not yet committed."""
        for output in self._staged:
            output.discard()

    def __enter__(self) -> Self:
        """Return the set."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Commit after a normal end of the block, discard after an exception."""
        if exc is None:
            self.commit()
        else:
            self.discard()


@contextmanager
def atomic_output(path: str | os.PathLike[str], *,
                  inputs: Iterable[str | os.PathLike[str]] = (),
                  output_set: OutputSet | None = None) -> Iterator[Path]:
    """Write one output file: yield the temporary path to write, rename it when the block ends.

    With ``output_set``, the file is staged in that set instead, and renamed when the set is.
    An OSError in the block (no space, I/O error) becomes an :class:`OutputError` naming the
    file; on any exception the temporary file is removed.

    Args:
        path: The output file.
        inputs: Input files and directories it must not be or lie in (without ``output_set``;
            a set has its own).
        output_set: The set to stage the file in, if any.

    Raises:
        OutputError: The output is refused, or cannot be written.
    """
    output = (output_set.stage(path) if output_set is not None
              else AtomicOutput(path, inputs=inputs))
    try:
        yield output.temp_path
    except OSError as err:
        output.discard()
        raise output.error(err) from err
    except BaseException:
        output.discard()
        raise
    if output_set is None:
        output.commit()
