"""A fleet run on Dask distributed: one task per bag, results streamed into the tables.

By default the run starts an embedded ``LocalCluster``: one worker process per core, one
thread each, scheduler, nannies and workers listening on 127.0.0.1 only, no dashboard. With
``scheduler`` it joins an existing cluster instead (``docs/fleet.md``).

The client submits a window of tasks (a few per worker thread), longest bag first so that a
long bag does not finish last alone, and takes results back as they complete
(``as_completed``), submitting the next bag for each; each outcome goes straight into the
part files (:class:`~tract_estimator.fleet.tables.PartWriter`) and is dropped. So the client
holds the job list (a few hundred bytes per bag) and a window of futures, not the results:
its memory stays flat in the number of bags until the final merge, which reads the tables
back (about 1 KB per bag and 0.2 KB per event in Arrow).

A bag is never split across tasks: the estimator is recursive (input timeouts, the observer,
the friction estimate), so the second half of a split bag would start from another state and
its outputs would no longer equal ``tract replay``'s. Longest-first ordering balances the
workers instead; a fleet is many bags, so only a bag longer than the whole run's share of
one worker would stand out.

A worker that dies (killed, out of memory) takes its task with it; the scheduler runs the task
again on another worker (up to ``distributed.scheduler.allowed-failures`` times, 3), so the
tables still come out complete. A bag that kills every worker it runs on becomes an error row.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.inputs import InputsConfig, load_inputs
from tract_estimator.config.params_file import load_params
from tract_estimator.fleet.errors import FleetClusterError, FleetError
from tract_estimator.fleet.sources import BagJob, output_names
from tract_estimator.fleet.storage import is_url, local_copy
from tract_estimator.fleet.tables import PartWriter, bag_schema, clear_parts, merge, replayed_keys
from tract_estimator.fleet.task import BagOutcome, BagTask, one_line, replay_bag
from tract_estimator.replay.offline import ReplaySettings
from tract_estimator.replay.summary import SummarySettings
from tract_estimator.replay.topic_matching import TopicRemap

if TYPE_CHECKING:
    import pyarrow as pa
    from distributed import Client, Future

    from tract_estimator.core.params import TractionParams
    from tract_estimator.runtime import EstimatorSettings

LOOPBACK = '127.0.0.1'
"""The only address an embedded cluster listens on."""
POLL_S = 0.02
"""Longest wait between two looks at the finished tasks and the stop request [s]."""


def default_workers() -> int:
    """One worker process per core this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else (
        os.cpu_count() or 1)


@dataclass(frozen=True, slots=True)
class FleetSettings:
    """How a fleet run replays its bags and where it writes.

    Attributes:
        out_dir: Folder of the tables (created).
        bags_out_dir: Folder of the per-bag output bags; None for none.
        workers: Worker processes of the embedded cluster; None for one per core.
        scheduler: Address of an existing Dask scheduler (``tcp://host:8786``); None to start
            an embedded cluster.
        resume: Skip the bags already replayed without error in ``out_dir``'s tables, and keep
            their rows; otherwise the tables hold this run's bags only.
        namespace: Namespace of the inputs in every bag; None to accept the only one of each.
        summary: Slip threshold and friction-drop fraction of the summaries.
        remaps: ``FROM:=TO`` rules for every bag, as ``tract replay --remap`` (the inputs'
            topics and types come from each parameter file's ``inputs.*``).
        tasks_per_worker: Tasks kept in flight per worker thread.
        flush_every_s: Longest time between two part files [s].
    """

    out_dir: Path
    bags_out_dir: Path | None = None
    workers: int | None = None
    scheduler: str | None = None
    resume: bool = False
    namespace: str | None = None
    summary: SummarySettings = field(default_factory=SummarySettings)
    remaps: tuple[TopicRemap, ...] = ()
    tasks_per_worker: int = 2
    flush_every_s: float = 2.0


@dataclass(frozen=True, slots=True)
class FleetResult:
    """What a fleet run did.

    Attributes:
        bags: The bag table as written (this run's rows and, with ``resume``, the earlier ones).
        events: The events table as written.
        jobs: Bags named by the arguments or manifest.
        skipped: Of those, bags ``resume`` found already replayed.
        finished: Bags this run replayed or found unreadable.
        recorded_s: Recording time of the bags this run replayed [s].
        interrupted: Whether the run was stopped before every bag was done.
        elapsed_s: Wall time of the run [s].
        cluster: Where it ran, in words.
        workers: Worker threads of the cluster at the start.
    """

    bags: pa.Table
    events: pa.Table
    jobs: int
    skipped: int
    finished: int
    recorded_s: float
    interrupted: bool
    elapsed_s: float
    cluster: str
    workers: int


@dataclass(slots=True)
class _Loaded:
    """A parameter file, loaded once by the client for all its bags."""

    params: TractionParams | None = None
    estimator: EstimatorSettings | None = None
    inputs: InputsConfig | None = None
    error: str = ''


def _load(path: str) -> _Loaded:
    try:
        with local_copy(path) as local:
            return _Loaded(params=load_params(local), estimator=load_settings(local),
                           inputs=load_inputs(local))
    except ParameterFileError as err:
        return _Loaded(error=one_line(str(err)))
    except (OSError, FleetError) as err:
        return _Loaded(error=one_line(f'{path}: cannot read the parameter file: {err}'))


def _size(path: str) -> int:
    """Bytes of a local bag (file or rosbag2 folder), for longest-first order; 0 if unknown."""
    if is_url(path):
        return 0
    try:
        if os.path.isdir(path):
            return sum(entry.stat().st_size for entry in os.scandir(path) if entry.is_file())
        return os.stat(path).st_size
    except OSError:
        return 0


class FleetCluster:
    """The embedded LocalCluster, or a connection to a running scheduler.

    Args:
        settings: ``scheduler`` to connect to one; otherwise ``workers`` worker processes
            (one per core when None) of one thread each, everything on 127.0.0.1.

    Raises:
        FleetClusterError: The scheduler cannot be reached within 10 s, or the embedded
            cluster does not start.
    """

    def __init__(self, settings: FleetSettings) -> None:
        """Start the cluster or connect to it."""
        from distributed import Client, LocalCluster

        self.cluster: LocalCluster | None = None
        if settings.scheduler is not None:
            try:
                self.client = Client(settings.scheduler, timeout='10s')
            except (OSError, TimeoutError, ValueError) as err:
                raise FleetClusterError(f'--scheduler {settings.scheduler}: cannot connect: '
                                        f'{err}') from err
            self.description = f'the Dask scheduler at {settings.scheduler}'
            return
        workers = settings.workers or default_workers()
        try:
            with _sigint_ignored_by_children():
                self.cluster = LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True, host=LOOPBACK,
                    scheduler_port=0, dashboard_address=f'{LOOPBACK}:0',
                    worker_dashboard_address=None, silence_logs=logging.ERROR)
        except (OSError, RuntimeError, TimeoutError) as err:
            raise FleetClusterError(f'cannot start the embedded Dask cluster of {workers} '
                                    f'workers: {err}') from err
        self.client = Client(self.cluster)
        self.description = f'an embedded LocalCluster, {workers} worker processes on {LOOPBACK}'

    @property
    def address(self) -> str:
        """The scheduler's address (``tcp://127.0.0.1:PORT`` for the embedded cluster)."""
        return str(self.client.scheduler_info()['address'])

    def close(self) -> None:
        """Disconnect; stop the embedded cluster."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


@contextlib.contextmanager
def _sigint_ignored_by_children() -> Iterator[None]:
    """SIGINT ignored while worker processes start: they inherit it and leave Ctrl-C to us.

    A Ctrl-C at the terminal reaches the whole process group; the client then stops the
    workers itself, after writing the tables, instead of each worker dying with a traceback.
    Only the main thread may change signal handlers; elsewhere nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _failed(job: BagJob, future: Future[Any]) -> BagOutcome:
    """The outcome of a task that raised (a bug, or a bag that killed every worker)."""
    error = future.exception()
    return BagOutcome(job=job, summary=None, replay_s=0.0,
                      error=one_line(f'{job.bag_path}: the task failed: '
                                     f'{type(error).__name__}: {error}'))


def run_fleet(jobs: Sequence[BagJob], settings: FleetSettings, *,
              client: Client | None = None,
              progress: Callable[[float], None] | None = None,
              should_stop: Callable[[], bool] | None = None) -> FleetResult:
    """Replay every job's bag on Dask workers and write the tables into ``settings.out_dir``.

    Args:
        jobs: The bags and their parameter files (:mod:`tract_estimator.fleet.sources`).
        settings: Cluster, output folders, resume and summary settings.
        client: A Dask client to run on (its cluster is left running); None to start the
            cluster ``settings`` asks for and stop it at the end.
        progress: Called with the fraction of this run's bags done.
        should_stop: Polled while waiting; when it returns True no further bag is started,
            the running ones are cancelled, and the tables are written with what finished.

    Returns:
        The tables and what the run did.

    Raises:
        FleetError: ``out_dir`` cannot be created.
        FleetClusterError: The cluster cannot be started or reached.
    """
    started = time.monotonic()
    stop = should_stop or (lambda: False)
    out_dir = settings.out_dir
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FleetError(f'--out {out_dir}: cannot create the folder: {err.strerror}') from err
    extra = list(dict.fromkeys(name for job in jobs for name, _ in job.extra))
    schema = bag_schema(extra)
    done = replayed_keys(out_dir) if settings.resume else set()
    if not settings.resume:
        clear_parts(out_dir)
    todo = [job for job in jobs if job.key not in done]
    names = output_names(jobs) if settings.bags_out_dir is not None else {}
    loaded: dict[str, _Loaded] = {}
    for job in todo:
        if not job.error and job.params_path not in loaded:
            loaded[job.params_path] = _load(job.params_path)
    writer = PartWriter(out_dir, schema, every_s=settings.flush_every_s)
    immediate = [job for job in todo if job.error or loaded[job.params_path].error]
    queued = sorted((job for job in todo if not (job.error or loaded[job.params_path].error)),
                    key=lambda job: -_size(job.bag_path))
    finished = 0
    recorded_s = 0.0
    total = len(todo)
    for job in immediate:
        writer.add(BagOutcome(job=job, summary=None, replay_s=0.0,
                              error=job.error or loaded[job.params_path].error))
        finished += 1
    if progress is not None and total:
        progress(finished / total)

    def task(job: BagJob) -> BagTask:
        entry = loaded[job.params_path]
        assert (entry.params is not None and entry.estimator is not None
                and entry.inputs is not None)
        out_path = (None if settings.bags_out_dir is None
                    else os.path.abspath(settings.bags_out_dir / names[job.key]))
        read_path = job.bag_path if is_url(job.bag_path) else os.path.abspath(job.bag_path)
        return BagTask(job=job, params=entry.params, read_path=read_path, out_path=out_path,
                       settings=ReplaySettings(
            estimator=entry.estimator, namespace=settings.namespace, summary=settings.summary,
            inputs=entry.inputs, remaps=settings.remaps))

    cluster = None
    description = 'the given Dask client'
    threads = 0
    interrupted = False
    try:
        if queued and not stop():
            if client is None:
                cluster = FleetCluster(settings)
                client, description = cluster.client, cluster.description
            threads = sum(int(worker.get('nthreads', 1))
                          for worker in client.scheduler_info()['workers'].values())
            for outcome in _stream(client, queued, task, window=max(
                    2, settings.tasks_per_worker * max(threads, 1)), stop=stop):
                writer.add(outcome)
                finished += 1
                if outcome.summary is not None:
                    recorded_s += outcome.summary.duration_s
                if progress is not None:
                    progress(finished / total)
        interrupted = finished < total
    finally:
        writer.flush()
        if cluster is not None:
            cluster.close()
    bags, events = merge(out_dir, schema, include_final=settings.resume)
    return FleetResult(bags=bags, events=events, jobs=len(jobs), skipped=len(jobs) - len(todo),
                       finished=finished, recorded_s=recorded_s, interrupted=interrupted,
                       elapsed_s=time.monotonic() - started, cluster=description,
                       workers=threads)


def _stream(client: Client, jobs: Sequence[BagJob], task: Callable[[BagJob], BagTask], *,
            window: int, stop: Callable[[], bool]) -> Iterator[BagOutcome]:
    """Each job's outcome as its task completes, with at most ``window`` tasks in flight.

    Stops early (cancelling what is in flight) when ``stop`` returns True.
    """
    from distributed import as_completed

    pending = iter(enumerate(jobs))
    in_flight: dict[str, BagJob] = {}
    completed = as_completed(with_results=True)

    def submit_next() -> None:
        for index, job in pending:
            key = f'tract-replay-{index}'
            in_flight[key] = job
            completed.add(client.submit(replay_bag, task(job), key=key, pure=False,
                                        retries=0))
            return

    for _ in range(window):
        submit_next()
    try:
        while in_flight:
            if stop():
                return
            batch = completed.next_batch(block=False)
            if not batch:
                time.sleep(POLL_S)
                continue
            for future, result in batch:
                job = in_flight.pop(future.key)
                yield result if future.status == 'finished' else _failed(job, future)
                submit_next()
    finally:
        if in_flight:
            client.cancel(list(completed.futures))
            completed.clear()
