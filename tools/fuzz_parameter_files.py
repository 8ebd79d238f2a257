"""Long fuzz run of the parameter-file reader: mutated files are read or refused, never crash.

Each case mutates one of the repository's parameter files (bytes flipped, tokens inserted,
ranges deleted or repeated, the text cut, spliced with another file, numbers replaced by edge
cases, re-encoded as UTF-16) and reads it as every ``tract`` command does
(``parameters_from_bytes``, then the physics and the ``estimator.*`` settings). A case passes
when it is read or refused with a ParameterFileError whose problems are one line each; any other
exception is a crash, and a case taking longer than ``--case-timeout`` is a hang. Crashing and
hanging inputs are written to ``--out`` to be reproduced::

    .venv/bin/python tools/fuzz_parameter_files.py --count 100000 --seed 1

Exit code 0 when there was no crash and no hang, 1 otherwise.
"""

from __future__ import annotations

import argparse
import random
import signal
import sys
import time
import traceback
from collections import Counter
from pathlib import Path
from types import FrameType

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.estimator_settings import settings_from_flat
from tract_estimator.config.params_file import parameters_from_bytes, params_from_flat

ROOT = Path(__file__).resolve().parents[1]

TOKENS = (b'*', b'&a ', b'*a', b'[', b']', b'{', b'}', b':', b': ', b'- ', b'\n', b'  ', b'\t',
          b'\x00', b'\xff', b'\xef\xbb\xbf', b'!!str ', b'!!float ', b'---\n', b'...\n', b'? ',
          b'|', b'>', b'"', b"'", b'%YAML 1.1\n', b'%TAG ! x\n', b'@', b'#', b',', b'[]', b'{}',
          b'ros__parameters:', b'/**:', b'vehicle:', b'gear_ratios: ', b'~')
NUMBERS = (b'1e999', b'-1e999', b'5e-324', b'1e-310', b'nan', b'.nan', b'-.inf', b'inf',
           b'0x10', b'010', b'08', b'1_000', b'-0', b'99999999999999999999', b'1.79169e3',
           b'0x1p3', b'yes', b'off', b'1500', b'[]', b'[1.0, 2]', b'"1.0"', b'1e-200', b'1e300')


class CaseTimeoutError(Exception):
    """One case took longer than its limit."""


def _alarm(signum: int, frame: FrameType | None) -> None:
    raise CaseTimeoutError


def mutate(rng: random.Random, corpus: list[bytes]) -> bytes:
    """One mutated parameter file."""
    content = bytearray(rng.choice(corpus))
    for _ in range(rng.randint(1, 8)):
        kind = rng.choice(('flip', 'insert', 'delete', 'cut', 'repeat', 'splice', 'number'))
        position = rng.randrange(max(1, len(content)))
        if kind == 'flip' and content:
            content[position] ^= 1 << rng.randrange(8)
        elif kind == 'insert':
            content[position:position] = rng.choice(TOKENS)
        elif kind == 'delete':
            del content[position:position + rng.randint(1, 40)]
        elif kind == 'cut':
            del content[position:]
        elif kind == 'repeat':
            content[position:position] = content[position:position + 200] * rng.randint(2, 60)
        elif kind == 'splice':
            other = rng.choice(corpus)
            start = rng.randrange(len(other))
            content[position:position] = other[start:start + rng.randint(1, 300)]
        else:
            digits = [index for index, byte in enumerate(content) if chr(byte).isdigit()]
            if digits:
                start = rng.choice(digits)
                end = start
                while end < len(content) and chr(content[end]) in '0123456789.eE+-':
                    end += 1
                content[start:end] = rng.choice(NUMBERS)
    if rng.random() < 0.05:
        return content.decode('utf-8', errors='replace').encode(rng.choice(('utf-16',
                                                                             'utf-16-le')))
    return bytes(content)


def read_all(data: bytes) -> str:
    """Read ``data`` as the CLI does: 'read' or 'refused' (ParameterFileError, one-line)."""
    try:
        flat = parameters_from_bytes(data, source='fuzzed.yaml')
        try:
            params_from_flat(flat, source='fuzzed.yaml')
        finally:
            settings_from_flat(flat, source='fuzzed.yaml')
    except ParameterFileError as err:
        if not err.problems or any('\n' in problem for problem in err.problems):
            raise AssertionError(f'a problem of more than one line: {err.problems!r}') from err
        return 'refused'
    return 'read'


def main(argv: list[str] | None = None) -> int:
    """Run the fuzz cases; print the counts; exit 1 on any crash or hang."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--count', type=int, default=100_000, help='cases (default 100000)')
    parser.add_argument('--seed', type=int, default=1, help='random seed (default 1)')
    parser.add_argument('--case-timeout', type=float, default=5.0, metavar='S',
                        help='longest time for one case before it counts as a hang [s]')
    parser.add_argument('--out', type=Path, default=ROOT / 'build' / 'fuzz-parameter-files',
                        help='where crashing and hanging inputs are written')
    arguments = parser.parse_args(argv)
    corpus = [path.read_bytes() for pattern in ('config/*.yaml', 'bags/*.yaml',
                                                'bags/independent/*.yaml',
                                                'examples/prototype/*.yaml')
              for path in sorted(ROOT.glob(pattern))]
    rng = random.Random(arguments.seed)
    outcomes: Counter[str] = Counter()
    signal.signal(signal.SIGALRM, _alarm)
    started = time.monotonic()
    for case in range(arguments.count):
        data = mutate(rng, corpus)
        signal.setitimer(signal.ITIMER_REAL, arguments.case_timeout)
        try:
            outcomes[read_all(data)] += 1
        except CaseTimeoutError:
            outcomes['hang'] += 1
            _keep(arguments.out, f'hang-{case}.yaml', data, 'took too long')
        except Exception:  # noqa: BLE001 -- counting every crash is the point
            outcomes['crash'] += 1
            _keep(arguments.out, f'crash-{case}.yaml', data, traceback.format_exc())
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
        if (case + 1) % 10_000 == 0:
            print(f'{case + 1} cases, {dict(outcomes)}', flush=True)
    elapsed = time.monotonic() - started
    print(f'parameter-file fuzz: {arguments.count} cases (seed {arguments.seed}) in '
          f'{elapsed:.1f} s: {outcomes["read"]} read, {outcomes["refused"]} refused with a '
          f'one-line error, {outcomes["crash"]} crashes, {outcomes["hang"]} hangs')
    return 1 if outcomes['crash'] or outcomes['hang'] else 0


def _keep(directory: Path, name: str, data: bytes, why: str) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / name).write_bytes(data)
    (directory / f'{name}.txt').write_text(why, encoding='utf-8')


if __name__ == '__main__':
    sys.exit(main())
