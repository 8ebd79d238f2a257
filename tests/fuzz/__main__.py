"""``python -m tests.fuzz``: a long fuzz run (``make fuzz``), reproducible from its seed.

Runs ``--cases`` mutated inputs of each ``--target`` in this one process (one core), prints a
progress line every ``--every`` cases and a summary at the end: cases accepted and refused,
and the distinct tracebacks and hangs found, each written with its input to ``--findings``
(``build/fuzz/<target>/``). ``--replay FILE`` runs one saved input again. Exit code 0 when
nothing was found, 1 otherwise.
"""

from __future__ import annotations

import argparse
import hashlib
import logging
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from tests.fuzz import targets as _targets  # noqa: F401 - registers the targets
from tests.fuzz.harness import TARGETS, Campaign, Finding, campaign, run_case

ROOT = Path(__file__).resolve().parents[2]


def _line(tally: Campaign) -> str:
    rate = tally.cases / tally.seconds if tally.seconds else 0.0
    return (f'{tally.target}: {tally.cases} cases in {tally.seconds:.0f} s ({rate:.0f}/s): '
            f'{tally.outcomes["accepted"]} accepted, {tally.outcomes["refused"]} refused, '
            f'{tally.count("traceback")} tracebacks, {tally.count("hang")} hangs')


def _save(finding: Finding, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    name = hashlib.sha256(finding.data).hexdigest()[:16]
    (folder / f'{name}.input').write_bytes(finding.data)
    (folder / f'{name}.txt').write_text(f'{finding.kind}: {finding.signature}\n\n'
                                        f'{finding.detail}', encoding='utf-8')
    return folder / f'{name}.input'


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the options and run."""
    parser = argparse.ArgumentParser(prog='python -m tests.fuzz', description=__doc__)
    parser.add_argument('--target', default='all',
                        help=f'comma-separated targets, or all ({", ".join(TARGETS)})')
    parser.add_argument('--cases', type=int, default=10_000, help='cases per target')
    parser.add_argument('--seed', type=int, default=1, help='random seed (same seed, same run)')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds after which one case counts as a hang')
    parser.add_argument('--every', type=int, default=5000, help='cases between progress lines')
    parser.add_argument('--findings', type=Path, default=ROOT / 'build' / 'fuzz',
                        help='where failing inputs are written')
    parser.add_argument('--replay', type=Path, metavar='FILE',
                        help='run one saved input of --target again, and show the outcome')
    parser.add_argument('--list', action='store_true', help='list the targets')
    options = parser.parse_args(argv)
    if options.list:
        for target in TARGETS.values():
            print(f'{target.name:<8} {target.description}')
        return 0
    # The bag layer warns about every bag read by a linear scan: thousands of lines here.
    logging.getLogger('tract_estimator').setLevel(logging.ERROR)
    names = list(TARGETS) if options.target == 'all' else options.target.split(',')
    unknown = [name for name in names if name not in TARGETS]
    if unknown:
        parser.error(f'unknown targets {", ".join(unknown)} (--list)')
    with tempfile.TemporaryDirectory(prefix='tract-fuzz-') as scratch:
        if options.replay is not None:
            outcome = run_case(TARGETS[names[0]], options.replay.read_bytes(), Path(scratch),
                               timeout_s=options.timeout)
            print(outcome.detail if isinstance(outcome, Finding) else outcome)
            return 1 if isinstance(outcome, Finding) else 0
        found = 0
        for name in names:
            start = time.monotonic()
            tally = campaign(TARGETS[name], cases=options.cases, seed=options.seed,
                             scratch=Path(scratch), timeout_s=options.timeout,
                             progress=lambda tally: print(_line(tally), flush=True),
                             progress_every=options.every)
            if tally.cases % options.every:
                print(_line(tally), flush=True)
            for signature, (finding, count) in tally.findings.items():
                saved = _save(finding, options.findings / name)
                print(f'  {finding.kind} x{count}: {signature} (input {saved})')
            found += len(tally.findings)
            print(f'{name}: done in {time.monotonic() - start:.0f} s', flush=True)
    return 1 if found else 0


if __name__ == '__main__':
    sys.exit(main())
