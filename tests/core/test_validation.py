"""Every parameter validation rule, with the message it gives."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import pytest

from tests.core.vehicles import gillespie_rwd
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.params import RoadParams, TractionParams


def _problems(**changes: dict[str, Any]) -> list[str]:
    base = gillespie_rwd()
    with pytest.raises(ParameterError) as caught:
        TractionParams(vehicle=replace(base.vehicle, **changes.get('vehicle', {})),
                       drivetrain=replace(base.drivetrain, **changes.get('drivetrain', {})),
                       road=replace(base.road, **changes.get('road', {})))
    return caught.value.problems


@pytest.mark.parametrize(
    ('group', 'field', 'value', 'message'),
    [
        ('vehicle', 'mass_kg', 0.0, 'vehicle.mass_kg = 0.0: must be in [50, 100000] kg'),
        ('vehicle', 'mass_kg', -5.0, 'vehicle.mass_kg = -5.0: must be in [50, 100000] kg'),
        ('vehicle', 'mass_kg', 5e-324, 'vehicle.mass_kg = 5e-324: must be in [50, 100000] kg'),
        ('vehicle', 'mass_kg', 1e308, 'vehicle.mass_kg = 1e+308: must be in [50, 100000] kg'),
        ('vehicle', 'wheelbase_m', 1e308, 'vehicle.wheelbase_m = 1e+308: must be in [0.5, 20] m'),
        ('vehicle', 'mass_kg', float('nan'), 'vehicle.mass_kg = nan: must be in [50, 100000] kg'),
        ('vehicle', 'cg_to_front_axle_m', 3.0,
         'vehicle.cg_to_front_axle_m = 3.0: must be inside the wheelbase, in [0.13716, 2.60604]'),
        ('vehicle', 'cg_to_front_axle_m', 0.0,
         'vehicle.cg_to_front_axle_m = 0.0: must be inside the wheelbase, in [0.13716, 2.60604]'),
        ('vehicle', 'cg_to_front_axle_m', float('nan'),
         'vehicle.cg_to_front_axle_m = nan: must be inside the wheelbase, in [0.13716, 2.60604]'),
        ('vehicle', 'cg_to_front_axle_m', 2.7432,
         'vehicle.cg_to_front_axle_m = 2.7432: must be inside the wheelbase, in '
         '[0.13716, 2.60604]'),
        ('vehicle', 'cg_height_m', 0.0, 'vehicle.cg_height_m = 0.0: must be in [0.05, 5] m'),
        ('vehicle', 'tire_radius_m', -0.3, 'vehicle.tire_radius_m = -0.3: must be in [0.1, 2] m'),
        ('vehicle', 'tire_radius_m', 1e-200,
         'vehicle.tire_radius_m = 1e-200: must be in [0.1, 2] m'),
        ('vehicle', 'tire_radius_m', 1e300,
         'vehicle.tire_radius_m = 1e+300: must be in [0.1, 2] m'),
        ('vehicle', 'track_rear_m', 0.0, 'vehicle.track_rear_m = 0.0: must be in [0.3, 5] m'),
        ('vehicle', 'wheel_inertia_kgm2', -1.0,
         'vehicle.wheel_inertia_kgm2 = -1.0: must be in [0, 1000] kg m^2'),
        ('vehicle', 'roll_stiffness_front_nm_per_rad', -1.0,
         'vehicle.roll_stiffness_front_nm_per_rad = -1.0: must be in [0, 1e+08] N m/rad'),
        ('road', 'friction_coefficient', 0.0,
         'road.friction_coefficient = 0.0: must be in [0.05, 2]'),
        ('road', 'friction_coefficient', 2.5,
         'road.friction_coefficient = 2.5: must be in [0.05, 2]'),
        ('road', 'grade_percent', 80.0, 'road.grade_percent = 80.0: must be in [-50, 50] %'),
        ('road', 'rolling_resistance_coefficient', 0.5,
         'road.rolling_resistance_coefficient = 0.5: must be in [0, 0.1]'),
        ('drivetrain', 'torque_bias_ratio', 0.5,
         'drivetrain.torque_bias_ratio = 0.5: must be in [1, 100]'),
        ('drivetrain', 'front_torque_fraction', 1.5,
         'drivetrain.front_torque_fraction = 1.5: must be in [0, 1]'),
        ('drivetrain', 'front_torque_fraction', -0.1,
         'drivetrain.front_torque_fraction = -0.1: must be in [0, 1]'),
        ('drivetrain', 'final_drive_ratio', 0.0,
         'drivetrain.final_drive_ratio = 0.0: must be in [0.5, 50]'),
        ('drivetrain', 'final_drive_ratio', 1e300,
         'drivetrain.final_drive_ratio = 1e+300: must be in [0.5, 50]'),
        ('drivetrain', 'reverse_ratio', -3.0,
         'drivetrain.reverse_ratio = -3.0: must be in [0.05, 50]'),
        ('drivetrain', 'gear_ratios', (3.5, 0.0, 1.36, 1.0, 0.78),
         'drivetrain.gear_ratios[1] = 0.0: must be in [0.05, 50]'),
        ('drivetrain', 'gear_ratios', (3.5,) * 33,
         'drivetrain.gear_ratios has 33 entries: must list at most 32 forward gears'),
        ('drivetrain', 'gear_efficiencies', (0.95, 1.2, 0.96, 0.97, 0.96),
         'drivetrain.gear_efficiencies[1] = 1.2: must be in [0.5, 1]'),
        ('drivetrain', 'gear_efficiencies', (0.95, 0.0, 0.96, 0.97, 0.96),
         'drivetrain.gear_efficiencies[1] = 0.0: must be in [0.5, 1]'),
        ('drivetrain', 'gear_efficiencies', (0.95, 0.95),
         'drivetrain.gear_efficiencies has 2 entries: must have one per gear, as '
         'drivetrain.gear_ratios has (5)'),
        ('drivetrain', 'gear_ratios', (),
         'drivetrain.gear_ratios = []: must list at least one forward gear'),
        ('drivetrain', 'layout', 'fourwd', "drivetrain.layout = 'fourwd': must be one of rwd | "
         'fwd | awd'),
        ('drivetrain', 'rear_axle', 'beam', "drivetrain.rear_axle = 'beam': must be one of solid "
         '| independent'),
        ('drivetrain', 'rear_differential', 'spool', "drivetrain.rear_differential = 'spool': "
         'must be one of open | locked | limited_slip'),
        ('drivetrain', 'engine_inertia_kgm2', -0.1,
         'drivetrain.engine_inertia_kgm2 = -0.1: must be in [0, 1000] kg m^2'),
    ],
)
def test_each_rule_names_parameter_value_and_range(group: str, field: str, value: object,
                                                   message: str) -> None:
    """A non-physical value is reported with its dotted name, its value and the range."""
    problems = _problems(**{group: {field: value}})
    assert any(problem.startswith(message) for problem in problems), problems


def test_every_problem_is_listed_at_once() -> None:
    """Several bad values give one error listing each of them."""
    problems = _problems(vehicle={'mass_kg': -1.0, 'cg_height_m': 0.0},
                         drivetrain={'torque_bias_ratio': 0.2},
                         road={'friction_coefficient': 9.0})
    assert len(problems) == 4
    with pytest.raises(ParameterError, match=r'^4 invalid parameters:'):
        replace(gillespie_rwd(), road=RoadParams(friction_coefficient=9.0),
                vehicle=replace(gillespie_rwd().vehicle, mass_kg=-1.0, cg_height_m=0.0),
                drivetrain=replace(gillespie_rwd().drivetrain, torque_bias_ratio=0.2))


def test_parameter_error_is_a_value_error() -> None:
    """Callers may catch ValueError."""
    assert issubclass(ParameterError, ValueError)


def test_with_friction_validates() -> None:
    """A friction override goes through the same checks."""
    with pytest.raises(ParameterError, match=r'road\.friction_coefficient = 2\.5'):
        gillespie_rwd().with_friction(2.5)
    assert gillespie_rwd().with_friction(0.3).road.friction_coefficient == 0.3
