"""The work of one fleet task: one bag replayed on a worker, its summary or its error.

:func:`replay_bag` runs in a Dask worker process. It calls the offline replay through
:func:`run_replay`, the one place that names the replay function, so that a faster entry
point with the same summary can take its place. A bag that cannot be read (missing,
corrupt, truncated, foreign: :class:`~tract_estimator.bag.errors.BagError`) or cannot be
fetched or written (:class:`OSError`) is not an exception of the task but its outcome: the
one-line error its row shows. Anything else (a bug) fails the task, and the client writes
that error into the row instead. A per-bag output (``--out-dir``) is written by the replay
through the bag layer's staged outputs (:mod:`tract_estimator.bag.output`): it appears only
when complete, and a bag that fails leaves none.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from tract_estimator.bag.errors import BagError
from tract_estimator.fleet.errors import FleetError
from tract_estimator.fleet.storage import local_copy
from tract_estimator.replay.offline import replay_offline

if TYPE_CHECKING:
    from tract_estimator.core.params import TractionParams
    from tract_estimator.fleet.sources import BagJob
    from tract_estimator.replay.offline import ReplaySettings
    from tract_estimator.replay.summary import ReplaySummary

@dataclass(frozen=True, slots=True)
class BagTask:
    """What a worker needs to replay one bag.

    Attributes:
        job: The bag and parameter file, as given and as read.
        params: The vehicle parameters, loaded once by the client from the parameter file.
        settings: Estimator settings of that file, namespace and summary settings.
        read_path: Where the worker reads the bag: ``job.bag_path`` made absolute by the
            client, since a worker's working folder is not the client's.
        out_path: Where to write the replay's output bag (``--out-dir``, absolute); None for
            none.
    """

    job: BagJob
    params: TractionParams
    settings: ReplaySettings
    read_path: str
    out_path: str | None = None


@dataclass(frozen=True, slots=True)
class BagOutcome:
    """What came of one task.

    Attributes:
        job: The task's job.
        summary: The replay's summary (``bag`` is the job's ``bag_path``, ``output`` the
            per-bag output or ''); None when the bag could not be replayed.
        error: The one-line reason it could not; '' when it replayed.
        replay_s: Wall time of the task on the worker [s].
    """

    job: BagJob
    summary: ReplaySummary | None
    error: str
    replay_s: float


def one_line(text: str) -> str:
    """``text`` with its line breaks turned into ``'; '``, for a table cell."""
    return '; '.join(line.strip() for line in str(text).splitlines() if line.strip())


def run_replay(bag: Path, params: TractionParams, out: Path | None,
               settings: ReplaySettings) -> ReplaySummary:
    """Replay ``bag`` into ``out`` (None: no bag): the one call of the replay in fleet runs."""
    return replay_offline(bag, params, out, settings=settings)


def _kept_replay(bag: Path, task: BagTask) -> ReplaySummary:
    """Replay into the per-bag output; the replay's writer renames it into place when complete."""
    assert task.out_path is not None
    return run_replay(bag, task.params, Path(task.out_path), task.settings)


def _summary_replay(bag: Path, task: BagTask) -> ReplaySummary:
    """Replay without an output bag: only the summary counts (the same as with one)."""
    return run_replay(bag, task.params, None, task.settings)


def replay_bag(task: BagTask) -> BagOutcome:
    """Replay one bag on a worker; its summary, or the reason it could not be replayed."""
    started = time.perf_counter()
    job = task.job
    if job.error:
        return BagOutcome(job=job, summary=None, error=job.error, replay_s=0.0)
    try:
        with local_copy(task.read_path) as bag:
            summary = (_kept_replay(bag, task) if task.out_path is not None
                       else _summary_replay(bag, task))
    except (BagError, FleetError) as err:
        return BagOutcome(job=job, summary=None, error=one_line(str(err)),
                          replay_s=time.perf_counter() - started)
    except OSError as err:
        reason = err.strerror or str(err)
        where = err.filename if err.filename is not None else job.bag_path
        return BagOutcome(job=job, summary=None, error=one_line(f'{where}: {reason}'),
                          replay_s=time.perf_counter() - started)
    return BagOutcome(job=job, summary=dataclasses.replace(summary, bag=job.bag_path),
                      error='', replay_s=time.perf_counter() - started)
