"""Reading ROS parameter files into TractionParams."""

from __future__ import annotations

from pathlib import Path

import pytest

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.params_file import load_params, read_parameter_file
from tract_estimator.core.params import Differential, Layout

CONFIG_DIR = Path(__file__).resolve().parents[2] / 'config'
DEFAULT_TEXT = (CONFIG_DIR / 'default.yaml').read_text()


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    return path


@pytest.mark.parametrize('name', sorted(p.name for p in CONFIG_DIR.glob('*.yaml')))
def test_every_shipped_config_loads(name: str) -> None:
    """Each file in config/ is a complete, valid vehicle."""
    params = load_params(CONFIG_DIR / name)
    assert params.vehicle.mass_kg > 0


def test_default_is_the_interfaces_example() -> None:
    """config/default.yaml holds the values listed in docs/interfaces.md."""
    params = load_params(CONFIG_DIR / 'default.yaml')
    assert params.vehicle.mass_kg == 1500.0
    assert params.drivetrain.layout is Layout.RWD
    assert params.drivetrain.gear_ratios == (3.8, 2.2, 1.5, 1.0, 0.8)
    assert params.road.friction_coefficient == 0.8


def test_node_name_form_under_a_namespace(tmp_path: Path) -> None:
    """A block for /car1/tract_estimator applies to that node, and overrides /**."""
    text = DEFAULT_TEXT + ('/car1/tract_estimator:\n  ros__parameters:\n    road:\n'
                           '      friction_coefficient: 0.3\n')
    path = _write(tmp_path, text)
    assert load_params(path).road.friction_coefficient == 0.3
    assert load_params(path, namespace='/car1').road.friction_coefficient == 0.3
    assert load_params(path, namespace='/car2').road.friction_coefficient == 0.8


def test_nested_namespace_form(tmp_path: Path) -> None:
    """The nested form car1: tract_estimator: ros__parameters: is read too."""
    body = DEFAULT_TEXT.split('ros__parameters:\n', 1)[1]
    text = 'car1:\n  tract_estimator:\n    ros__parameters:\n' + ''.join(
        f'  {line}\n' for line in body.splitlines())
    params = load_params(_write(tmp_path, text), namespace='car1')
    assert params.drivetrain.rear_differential is Differential.OPEN


def test_missing_and_unknown_keys_are_listed(tmp_path: Path) -> None:
    """A missing key and a misspelt one are both reported, with the file's name."""
    text = DEFAULT_TEXT.replace('      mass_kg: 1500.0\n', '      mas_kg: 1500.0\n')
    path = _write(tmp_path, text)
    with pytest.raises(ParameterFileError) as caught:
        load_params(path)
    problems = caught.value.problems
    assert any(p.startswith('vehicle.mass_kg: missing') for p in problems)
    assert any(p.startswith('vehicle.mas_kg: unknown parameter; vehicle has: mass_kg') for p in
               problems)
    assert str(path) in str(caught.value)


@pytest.mark.parametrize(
    ('old', 'new', 'message'),
    [
        ('mass_kg: 1500.0', 'mass_kg: 1500',
         'vehicle.mass_kg = 1500: must be a floating-point number (write 1500.0'),
        ('mass_kg: 1500.0', 'mass_kg: heavy', "vehicle.mass_kg = 'heavy': must be a floating"),
        ('layout: rwd', 'layout: 4wd', "drivetrain.layout = '4wd': must be one of rwd | fwd"),
        ('gear_ratios: [3.8, 2.2, 1.5, 1.0, 0.8]', 'gear_ratios: 3.8',
         'drivetrain.gear_ratios = 3.8: must be a non-empty list of floating-point numbers'),
        ('gear_ratios: [3.8, 2.2, 1.5, 1.0, 0.8]', 'gear_ratios: [3.8, 2.2, 1.5, 1.0]',
         'drivetrain.gear_efficiencies has 5 entries: must have one per gear'),
        ('friction_coefficient: 0.8', 'friction_coefficient: 2.5',
         'road.friction_coefficient = 2.5: must be in [0.05, 2]'),
    ],
)
def test_type_and_range_problems(tmp_path: Path, old: str, new: str, message: str) -> None:
    """Wrong types, unknown choices and ranges are named with the value."""
    path = _write(tmp_path, DEFAULT_TEXT.replace(old, new))
    with pytest.raises(ParameterFileError) as caught:
        load_params(path)
    assert any(problem.startswith(message) for problem in caught.value.problems), (
        caught.value.problems)


def test_optional_parameters_take_defaults() -> None:
    """grade, rolling resistance and drag default to zero, reproducing the book."""
    params = load_params(CONFIG_DIR / 'gillespie_rwd.yaml')
    assert params.road.grade_percent == 0.0
    assert params.road.rolling_resistance_coefficient == 0.0
    assert params.vehicle.drag_area_m2 == 0.0


@pytest.mark.parametrize(
    ('text', 'message'),
    [
        ('/**:\n  ros__parameters: {vehicle: [1.0, 2.0\n', 'not valid YAML at line 3'),
        ('- just a list\n', 'expected a mapping'),
        ('other_node:\n  ros__parameters:\n    a: 1.0\n', "no ros__parameters block for node "
         "'tract_estimator'"),
    ],
)
def test_unreadable_files(tmp_path: Path, text: str, message: str) -> None:
    """Broken YAML and files for other nodes give a clear error naming the file."""
    path = _write(tmp_path, text)
    with pytest.raises(ParameterFileError, match=message) as caught:
        load_params(path)
    assert caught.value.source == str(path)


def test_missing_file(tmp_path: Path) -> None:
    """A file that does not exist is named in the error."""
    with pytest.raises(ParameterFileError, match='cannot read the file'):
        load_params(tmp_path / 'nope.yaml')


def test_other_groups_pass_through(tmp_path: Path) -> None:
    """Node-only groups such as estimator.* are returned but not checked by the core."""
    text = DEFAULT_TEXT + '    estimator:\n      gear_timeout_s: 2.0\n'
    flat = read_parameter_file(_write(tmp_path, text))
    assert flat['estimator.gear_timeout_s'] == 2.0
    assert load_params(_write(tmp_path, text)).vehicle.mass_kg == 1500.0
