"""A bounded fuzz run in the suite: mutated bags and CDR give a BagError or a valid result.

A few hundred cases per target (a few seconds), drawn by hypothesis so that a failing case is
shrunk to a small edit list, and derandomised so the suite is the same on every run; the long
exploring run is ``make fuzz`` (``python -m tests.fuzz``). Each case runs under the harness's
watchdog: a case longer than 10 s fails as a hang.
"""

from __future__ import annotations

import random
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz.harness import TARGETS, Finding, Target, campaign, run_case
from tests.fuzz.targets import Edit, apply_edits
from tract_estimator.bag.errors import BagError

_FUZZ = settings(max_examples=250, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

edits = st.lists(st.builds(
    Edit, kind=st.integers(0, 6), region=st.integers(0, 3),
    where=st.floats(0.0, 1.0, allow_nan=False), size=st.integers(1, 512),
    payload=st.binary(min_size=1, max_size=64)), min_size=1, max_size=3)


@pytest.fixture(scope='module')
def scratch() -> Iterator[Path]:
    """A directory the cases write their files in."""
    with tempfile.TemporaryDirectory(prefix='tract-fuzz-') as folder:
        yield Path(folder)


@pytest.fixture(scope='module')
def seeds(scratch: Path) -> dict[str, list[bytes]]:
    """Each target's seed inputs, built once."""
    return {name: target.seeds(scratch) for name, target in TARGETS.items()}


def _check(target: Target, data: bytes, scratch: Path) -> None:
    outcome = run_case(target, data, scratch, timeout_s=10.0)
    if isinstance(outcome, Finding):
        pytest.fail(f'{outcome.kind}: {outcome.signature}\n{outcome.detail}')


@pytest.mark.parametrize('name', ['bag', 'repair'])
def test_mutated_bags(name: str, scratch: Path, seeds: dict[str, list[bytes]]) -> None:
    """Bags with bytes flipped, set, cut, inserted or deleted: a BagError or a valid replay."""

    @_FUZZ
    @given(seed=st.integers(0, 100), changes=edits)
    def check(seed: int, changes: list[Edit]) -> None:
        data = seeds[name][seed % len(seeds[name])]
        _check(TARGETS[name], apply_edits(data, changes), scratch)

    check()


@_FUZZ
@given(data=st.data())
def test_mutated_cdr(data: st.DataObject, scratch: Path, seeds: dict[str, list[bytes]]) -> None:
    """CDR messages mutated: the fixed decode gives None or values, the decoders a BagError."""
    seed = data.draw(st.sampled_from(seeds['cdr']))
    rng = random.Random(data.draw(st.integers(0, 2**32 - 1)))
    _check(TARGETS['cdr'], TARGETS['cdr'].mutate(seed, rng), scratch)


@_FUZZ
@given(data=st.data())
def test_mutated_node_inputs(data: st.DataObject, scratch: Path,
                             seeds: dict[str, list[bytes]]) -> None:
    """Input CDR mutated, as a raw subscription hands it over: a sample or InputDecodeError."""
    seed = data.draw(st.sampled_from(seeds['node-input']))
    rng = random.Random(data.draw(st.integers(0, 2**32 - 1)))
    _check(TARGETS['node-input'], TARGETS['node-input'].mutate(seed, rng), scratch)


def test_random_campaign_finds_nothing(scratch: Path) -> None:
    """The long run's own random mutator, briefly, on every target."""
    for target in TARGETS.values():
        tally = campaign(target, cases=100, seed=12, scratch=scratch)
        assert tally.cases == 100
        assert not tally.findings, [finding.detail for finding, _ in tally.findings.values()]


def test_harness_reports_a_traceback_and_a_hang(scratch: Path) -> None:
    """An unexpected exception is a traceback finding; a case past its time is a hang."""
    def crash(data: bytes, folder: Path) -> None:
        raise KeyError(data)

    def hang(data: bytes, folder: Path) -> None:
        while True:
            time.sleep(0.01)

    def refuse(data: bytes, folder: Path) -> None:
        raise BagError('bad')

    def make(run: object) -> Target:
        return Target(name='test', description='', seeds=lambda folder: [b''],
                      run=run, expected=(BagError,),  # type: ignore[arg-type]
                      mutate=lambda data, rng: data)

    crashed = run_case(make(crash), b'x', scratch)
    assert isinstance(crashed, Finding) and crashed.kind == 'traceback'
    assert crashed.signature.startswith('KeyError at test_fuzz.py')
    hung = run_case(make(hang), b'x', scratch, timeout_s=0.2)
    assert isinstance(hung, Finding) and hung.kind == 'hang'
    assert run_case(make(refuse), b'x', scratch) == 'refused'
