"""The fuzz harness: targets, mutations, and one case run under a watchdog.

A :class:`Target` is a name, a way to build seed inputs, a mutation, the code under test and
the exceptions that count as a clean refusal. :func:`run_case` runs one input and classifies
it: ``accepted`` (it ran through), ``refused`` (an expected exception), or a :class:`Finding`
(any other exception, a traceback; or a run longer than the timeout, a hang). Targets register
themselves in :data:`TARGETS` (``tests/fuzz/targets.py``); ``python -m tests.fuzz`` and
``tests/fuzz/test_fuzz.py`` take them from there, so a new target is one :func:`register` call.
"""

from __future__ import annotations

import random
import signal
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

Mutation = Callable[[bytes, random.Random], bytes]
"""Makes a mutated input from a seed."""


@dataclass(frozen=True, slots=True)
class Target:
    """One thing to fuzz.

    Attributes:
        name: Its name on the command line (``--target bag``).
        description: One line for ``--list``.
        seeds: Builds the seed inputs, given a scratch directory.
        run: Runs the code under test on one input (a scratch directory to write in); returns
            normally when the input was accepted.
        expected: Exceptions that are a clean refusal of a bad input.
        mutate: Makes a mutated input from a seed.
    """

    name: str
    description: str
    seeds: Callable[[Path], list[bytes]]
    run: Callable[[bytes, Path], None]
    expected: tuple[type[BaseException], ...]
    mutate: Mutation


TARGETS: dict[str, Target] = {}
"""Every registered target by name."""


def register(target: Target) -> Target:
    """Add ``target`` to :data:`TARGETS` (a name once only)."""
    if target.name in TARGETS:
        raise ValueError(f'fuzz target {target.name!r} is registered already')
    TARGETS[target.name] = target
    return target


@dataclass(frozen=True, slots=True)
class Finding:
    """A case that neither ran through nor was refused cleanly.

    Attributes:
        kind: ``traceback`` or ``hang``.
        signature: What makes two findings the same bug: exception type and innermost frame.
        detail: The traceback (or where the hang was interrupted).
        data: The input.
    """

    kind: str
    signature: str
    detail: str
    data: bytes = field(repr=False)


class _Hang(BaseException):
    """Raised in the main thread by the watchdog: the case ran past its time."""


def _raise_hang(signum: int, frame: FrameType | None) -> None:
    raise _Hang


def _signature(error: BaseException) -> str:
    frames = traceback.extract_tb(error.__traceback__)
    where = f'{Path(frames[-1].filename).name}:{frames[-1].lineno}' if frames else '?'
    return f'{type(error).__name__} at {where}'


def run_case(target: Target, data: bytes, scratch: Path, *,
             timeout_s: float = 10.0) -> str | Finding:
    """Run one input; ``'accepted'``, ``'refused'`` or a :class:`Finding`.

    The watchdog sends SIGUSR1 to this thread after ``timeout_s``; its handler ends the case as
    a hang. Call from the main thread (signal handlers run there only).
    """
    main = threading.get_ident()
    watchdog = threading.Timer(timeout_s, signal.pthread_kill, args=(main, signal.SIGUSR1))
    previous = signal.signal(signal.SIGUSR1, _raise_hang)
    watchdog.start()
    try:
        target.run(data, scratch)
    except _Hang as hang:
        return Finding(kind='hang', signature=f'hang in {_signature(hang)}',
                       detail=''.join(traceback.format_exception(hang)), data=data)
    except target.expected:
        return 'refused'
    except Exception as error:  # noqa: BLE001 - what the fuzzer is looking for
        return Finding(kind='traceback', signature=_signature(error),
                       detail=''.join(traceback.format_exception(error)), data=data)
    finally:
        watchdog.cancel()
        watchdog.join()
        signal.signal(signal.SIGUSR1, previous)
    return 'accepted'


@dataclass(slots=True)
class Campaign:
    """The tally of a fuzz run.

    Attributes:
        target: The target's name.
        cases: Cases run.
        outcomes: ``accepted`` / ``refused`` -> count.
        findings: Distinct findings by signature (the first input of each), with a count.
        seconds: Wall time [s].
    """

    target: str
    cases: int = 0
    outcomes: dict[str, int] = field(default_factory=lambda: {'accepted': 0, 'refused': 0})
    findings: dict[str, tuple[Finding, int]] = field(default_factory=dict)
    seconds: float = 0.0

    def add(self, outcome: str | Finding) -> None:
        """Count one case."""
        self.cases += 1
        if isinstance(outcome, Finding):
            first, count = self.findings.get(outcome.signature, (outcome, 0))
            self.findings[outcome.signature] = (first, count + 1)
        else:
            self.outcomes[outcome] += 1

    def count(self, kind: str) -> int:
        """Findings of ``kind`` (``traceback`` or ``hang``), every case counted."""
        return sum(count for finding, count in self.findings.values() if finding.kind == kind)


def campaign(target: Target, *, cases: int, seed: int, scratch: Path, timeout_s: float = 10.0,
             progress: Callable[[Campaign], None] | None = None,
             progress_every: int = 1000) -> Campaign:
    """Run ``cases`` mutated inputs of ``target`` from its seeds, reproducibly from ``seed``.

    The target's name is part of the random seed, so that two targets sharing seed inputs do
    not draw the same cases.
    """
    rng = random.Random(f'{seed}:{target.name}')
    seeds = target.seeds(scratch)
    tally = Campaign(target=target.name)
    start = time.monotonic()
    for number in range(cases):
        data = target.mutate(rng.choice(seeds), rng)
        tally.add(run_case(target, data, scratch, timeout_s=timeout_s))
        if progress is not None and (number + 1) % progress_every == 0:
            tally.seconds = time.monotonic() - start
            progress(tally)
    tally.seconds = time.monotonic() - start
    return tally
