"""The bench says when its child processes may have run another build than it does."""

from __future__ import annotations

from bench.__main__ import build_warning, child_build_status
from tract_estimator.compiled import build_status


def test_a_child_started_now_runs_this_processs_build() -> None:
    """With nothing edited since make setup, a new process imports what this one did."""
    assert child_build_status() == build_status()


def test_a_changed_build_is_one_warning_naming_both() -> None:
    """No line when all three agree; otherwise one naming what ran where."""
    compiled, pure = 'mypyc (25 modules)', 'pure Python (source changed: core/model.py)'
    assert build_warning(compiled, compiled, compiled) == ''
    warning = build_warning(compiled, compiled, pure)
    assert warning.startswith('WARNING: the build changed') and '\n' not in warning
    assert compiled in warning and pure in warning
