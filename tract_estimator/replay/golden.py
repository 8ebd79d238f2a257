"""Stored expectations of the committed bags, for change detection: ``bags/<name>.expected.json``.

Each file holds the summary numbers a replay of the bag with its own parameter file must
reproduce, with the tolerances they are compared at. They are written by this code, so they
detect change rather than error (``tests/replay/test_change_detection.py``). The replay is
deterministic, so the tolerances only absorb last-bit differences between floating-point
libraries: one output period for times, 1e-6 for the margin, 0.01 percentage points for load
errors.
Regenerate with ``tract sim --all --out-dir bags --update-expected``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from tract_estimator.bag.output import atomic_output
from tract_estimator.replay.summary import ReplaySummary

TOLERANCES: dict[str, float] = {
    'min_margin': 1e-6,
    'time_s': 0.011,
    'load_pct': 0.01,
}
"""Absolute tolerances: margin [-], durations [s], load errors [percentage points]."""


def expectation(summary: ReplaySummary, *, scenario: str, params: str) -> dict[str, Any]:
    """The expected-file content for a replay summary."""
    return {
        'scenario': scenario,
        'params': params,
        'tolerances': dict(TOLERANCES),
        'outputs': summary.outputs,
        'status_counts': summary.status_counts,
        'min_margin': summary.min_margin,
        'time_over_limit_s': summary.time_over_limit_s,
        'cap_active_s': summary.cap_active_s,
        'truth_compared': summary.truth_compared,
        'load_rms_pct': {error.wheel: error.rms_pct for error in summary.load_errors},
        'load_max_pct': {error.wheel: error.max_pct for error in summary.load_errors},
    }


def write_expectation(path: str | Path, content: dict[str, Any]) -> None:
    """Write an expected file (sorted keys, so regenerating unchanged numbers changes nothing).

    The file appears only when complete (:func:`~tract_estimator.bag.output.atomic_output`).
    """
    with atomic_output(path) as temp:
        temp.write_text(json.dumps(content, indent=2, sort_keys=True) + '\n', encoding='utf-8')


def read_expectation(path: str | Path) -> dict[str, Any]:
    """Read an expected file."""
    content: dict[str, Any] = json.loads(Path(path).read_text(encoding='utf-8'))
    return content


def differences(expected: dict[str, Any], summary: ReplaySummary) -> list[str]:
    """Every summary number outside its tolerance, one line each; empty when all agree."""
    actual = expectation(summary, scenario=expected['scenario'], params=expected['params'])
    tolerances = expected['tolerances']
    found = []
    for key in ('outputs', 'status_counts', 'truth_compared'):
        if actual[key] != expected[key]:
            found.append(f'{key}: {actual[key]!r}, expected {expected[key]!r}')

    def close(name: str, have: float | None, want: float | None, tolerance: float) -> None:
        if have is None or want is None:
            if have is not want:
                found.append(f'{name}: {have!r}, expected {want!r}')
        elif not math.isclose(have, want, rel_tol=0.0, abs_tol=tolerance):
            found.append(f'{name}: {have!r}, expected {want!r} +- {tolerance:g}')

    close('min_margin', actual['min_margin'], expected['min_margin'], tolerances['min_margin'])
    for key in ('time_over_limit_s', 'cap_active_s'):
        close(key, actual[key], expected[key], tolerances['time_s'])
    for key in ('load_rms_pct', 'load_max_pct'):
        if set(actual[key]) != set(expected[key]):
            found.append(f'{key}: wheels {sorted(actual[key])}, expected {sorted(expected[key])}')
            continue
        for wheel, want in expected[key].items():
            close(f'{key}.{wheel}', actual[key][wheel], want, tolerances['load_pct'])
    return found
