"""Writing an output file under its final name only once it is complete."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from tract_estimator.can.errors import CanInputError


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside ``path``, renamed to ``path`` when the block completes.

    The temporary file (``.NAME.PID.tmp`` in the same directory, so the rename is atomic) is
    removed if the block raises, KeyboardInterrupt included: ``path`` then keeps what it held
    before, and never holds a half-written file.

    Raises:
        CanInputError: The directory of ``path`` does not exist, or ``path`` is a directory.
    """
    final = Path(path)
    if not final.parent.is_dir():
        raise CanInputError(f'{final}: the directory {final.parent} does not exist')
    if final.is_dir():
        raise CanInputError(f'{final}: is a directory, not a file name')
    temporary = final.with_name(f'.{final.name}.{os.getpid()}.tmp')
    try:
        yield temporary
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    try:
        os.replace(temporary, final)
    except OSError as err:
        temporary.unlink(missing_ok=True)
        raise CanInputError(f'{final}: cannot write: {err.strerror}') from err
