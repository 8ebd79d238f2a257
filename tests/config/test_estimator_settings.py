"""The estimator.* parameters: one table for the node and the offline tools."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.estimator_settings import (
    ESTIMATOR_PARAMETERS,
    load_settings,
    settings_from_flat,
)
from tract_estimator.config.parameter_schema import ParameterKind
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.friction import FrictionMode, FrictionSettings
from tract_estimator.runtime import EstimatorSettings

REPO = Path(__file__).resolve().parents[2]
DEFAULT_TEXT = (REPO / 'config' / 'default.yaml').read_text(encoding='utf-8')


def _with_estimator(tmp_path: Path, lines: str) -> Path:
    path = tmp_path / 'params.yaml'
    path.write_text(DEFAULT_TEXT.rstrip('\n') + '\n    estimator:\n' + lines, encoding='utf-8')
    return path


def test_table_mirrors_the_settings_dataclasses() -> None:
    """One parameter per EstimatorSettings and FrictionSettings field, same names and defaults."""
    defaults = EstimatorSettings()
    assert [spec.name for spec in ESTIMATOR_PARAMETERS] == [
        *(f'estimator.{item.name}' for item in fields(EstimatorSettings)
          if item.name != 'friction'),
        *(f'estimator.friction.{item.name}' for item in fields(FrictionSettings))]
    for spec in ESTIMATOR_PARAMETERS:
        group, _, name = spec.name.rpartition('.')
        owner = defaults.friction if group == 'estimator.friction' else defaults
        assert spec.default == getattr(owner, name)
        if spec.kind is ParameterKind.DOUBLE and group == 'estimator.friction':
            assert spec.range is not None and isinstance(spec.default, float)
            assert spec.range.low <= spec.default <= spec.range.high


def test_friction_settings_are_read_and_checked() -> None:
    """estimator.friction.mode picks the mode; a value out of range names the parameter."""
    settings = settings_from_flat({'estimator.friction.mode': 'fixed',
                                   'estimator.friction.relaxation_time_s': 2.0})
    assert settings.friction == FrictionSettings(mode=FrictionMode.FIXED, relaxation_time_s=2.0)
    with pytest.raises(ParameterError) as caught:
        settings_from_flat({'estimator.friction.mode': 'guess',
                            'estimator.friction.peak_slip': 50.0})
    assert caught.value.problems == [
        "estimator.friction.mode = 'guess': must be one of online | fixed",
        'estimator.friction.peak_slip = 50.0: must be in [0.01, 10]']


def test_missing_keys_take_the_defaults_and_other_groups_are_ignored() -> None:
    """A flat dict without estimator.* keys gives the default settings."""
    assert settings_from_flat({'vehicle.mass_kg': 1500.0, 'diagnostics.period_s': 1}) == (
        EstimatorSettings())


def test_every_problem_is_listed() -> None:
    """An integer, a string, an unknown key and an out-of-range value are all reported."""
    with pytest.raises(ParameterError) as caught:
        settings_from_flat({'estimator.gear_timeout_s': 1,
                            'estimator.max_abs_torque_nm': 'big',
                            'estimator.engine_timeout_s': 0.5,
                            'estimator.slip_speed_floor_mps': -1.0})
    problems = caught.value.problems
    assert len(problems) == 4
    assert any('estimator.gear_timeout_s = 1' in line and 'write 1.0' in line
               for line in problems)
    assert any('estimator.max_abs_torque_nm' in line for line in problems)
    assert any(line.startswith('estimator.engine_timeout_s: unknown parameter')
               for line in problems)
    assert any('estimator.slip_speed_floor_mps = -1.0' in line for line in problems)


def test_load_settings_reads_the_parameter_file(tmp_path: Path) -> None:
    """load_settings returns the file's estimator values and the defaults for the rest."""
    path = _with_estimator(tmp_path, '      gear_timeout_s: 0.05\n'
                                     '      fallback_torque_cap_nm: 12.5\n')
    settings = load_settings(path)
    assert settings.gear_timeout_s == 0.05
    assert settings.fallback_torque_cap_nm == 12.5
    assert settings.engine_torque_timeout_s == EstimatorSettings().engine_torque_timeout_s


def test_load_settings_names_the_file(tmp_path: Path) -> None:
    """A bad value is a ParameterFileError naming the file and the parameter."""
    path = _with_estimator(tmp_path, '      gear_timeout_s: 0.0\n')
    with pytest.raises(ParameterFileError) as caught:
        load_settings(path)
    assert str(path) in str(caught.value)
    assert 'estimator.gear_timeout_s = 0.0' in str(caught.value)
