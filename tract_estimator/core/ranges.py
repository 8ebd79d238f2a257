"""The allowed range of every numeric parameter, with the reason for it: the one table of them.

A range is closed, ``[low, high]``, and physically plausible rather than merely "finite and
positive": a tire radius of 1e-200 m is finite and positive, and divides the driveline's
inertia into infinity. Inside these ranges every formula of the core stays finite for inputs
within the estimator's plausibility limits (``tests/runtime/test_parameter_ranges.py`` checks
it over random parameter sets).

The core's dataclasses check their values against these tables at construction; the parameter
schema (:mod:`tract_estimator.config.parameter_schema`) takes its ranges from here, so the
node's ``ParameterDescriptor`` ranges (which rclpy itself enforces), its ``--help``, the
``tract`` commands' file reader and the core all apply the same numbers with the same words.
Relations between parameters (the CG inside the wheelbase, one efficiency per gear) stay with
the dataclasses that know them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Mapping


@dataclass(frozen=True, slots=True)
class Range:
    """A closed interval a parameter must lie in.

    Attributes:
        low: Smallest allowed value, in the parameter's unit.
        high: Largest allowed value.
        unit: The unit as written after the interval (``'m'``, ``'N m/rad'``, ``''``).
        why: What the bounds correspond to, for the descriptor and ``--help``.
    """

    low: float
    high: float
    unit: str
    why: str

    def contains(self, value: float) -> bool:
        """Whether ``value`` is a finite number in ``[low, high]`` (NaN never is)."""
        return math.isfinite(value) and self.low <= value <= self.high

    @property
    def interval(self) -> str:
        """The interval with its unit, e.g. ``[0.1, 2] m``."""
        text = f'[{self.low:g}, {self.high:g}]'
        return f'{text} {self.unit}' if self.unit else text

    def problem(self, name: str, value: float) -> str | None:
        """The problem line for ``value`` of parameter ``name``, or None when it is in range.

        The same words serve the node (at start-up and for a refused update) and the CLI.
        """
        if self.contains(value):
            return None
        return f'{name} = {value!r}: must be in {self.interval}'

    @property
    def constraint(self) -> str:
        """The range and its reason, as the descriptor's ``additional_constraints`` says it."""
        return f'in {self.interval}: {self.why}'


def check(problems: list[str], ranges: Mapping[str, Range], prefix: str, name: str,
          value: float) -> None:
    """Append the problem line of ``prefix.name`` if ``value`` lies outside ``ranges[name]``."""
    problem = ranges[name].problem(f'{prefix}.{name}', value)
    if problem:
        problems.append(problem)


MAX_FORWARD_GEARS = 32
"""Most forward gears a drivetrain may list (heavy trucks have up to 18; some tractors 32)."""

_EFFICIENCY = Range(0.5, 1.0, '', 'overall driveline efficiency eta_tf: any real driveline '
                    'passes more than half its power (cars 0.85-0.97); 1 is lossless')
_GEAR_RATIO = Range(0.05, 50.0, '', 'a transmission ratio, from deep overdrive (0.5) to a '
                    "truck's crawler gear (15)")
_INERTIA = Range(0.0, 1000.0, 'kg m^2', 'a car engine 0.2, a car wheel 1, a heavy-truck '
                 'flywheel 5, an earthmover wheel several hundred; 0 neglects it')
_ROLL_STIFFNESS = Range(0.0, 1.0e8, 'N m/rad', 'a car axle 2e4-1e5, a heavy truck axle '
                        'up to 1e7; 0 for an axle that takes no roll moment')
_TRACK = Range(0.3, 5.0, 'm', 'a kart 0.3-1 m, a car 1.5 m, a mining truck 5 m')

VEHICLE_RANGES: Mapping[str, Range] = MappingProxyType({
    'mass_kg': Range(50.0, 100_000.0, 'kg', 'a kart with its driver to a loaded heavy truck'),
    'wheelbase_m': Range(0.5, 20.0, 'm', 'a kart (1 m) to an articulated bus (~18 m)'),
    'cg_to_front_axle_m': Range(0.0, 20.0, 'm', 'as the wheelbase; it must also lie strictly '
                                'inside the wheelbase'),
    'cg_height_m': Range(0.05, 5.0, 'm', 'a kart (0.1 m) to a loaded high-sided truck (2.5 m)'),
    'track_front_m': _TRACK,
    'track_rear_m': _TRACK,
    'tire_radius_m': Range(0.1, 2.0, 'm', "a kart's 0.13 m to an earthmover's 1.8 m"),
    'roll_stiffness_front_nm_per_rad': _ROLL_STIFFNESS,
    'roll_stiffness_rear_nm_per_rad': _ROLL_STIFFNESS,
    'wheel_inertia_kgm2': _INERTIA,
    'drag_area_m2': Range(0.0, 20.0, 'm^2', 'C_D A of a car 0.6-0.8, a truck with trailer '
                          '~10; 0 neglects drag'),
    'pitch_frequency_hz': Range(0.0, 20.0, 'Hz', 'body pitch modes are 1-3 Hz, a stiff racing '
                                'car under 10 Hz; 0 takes the transfer as instantaneous'),
    'pitch_damping_ratio': Range(0.01, 0.99, '', 'a road car 0.2-0.5; underdamped, as the '
                                 'second-order pitch model needs'),
})
"""Ranges of the :class:`~tract_estimator.core.params.VehicleParams` fields."""

DRIVETRAIN_RANGES: Mapping[str, Range] = MappingProxyType({
    'torque_bias_ratio': Range(1.0, 100.0, '', '1 is an open differential, a Torsen 2-5; '
                               'beyond 100 it is locked'),
    'front_torque_fraction': Range(0.0, 1.0, '', 'a share of the drive force'),
    'gear_ratios': _GEAR_RATIO,
    'gear_efficiencies': _EFFICIENCY,
    'reverse_ratio': _GEAR_RATIO,
    'reverse_efficiency': _EFFICIENCY,
    'final_drive_ratio': Range(0.5, 50.0, '', 'a car axle 2.5-4.5, a truck axle with hub '
                               'reduction up to ~20'),
    'engine_inertia_kgm2': _INERTIA,
    'driveshaft_inertia_kgm2': _INERTIA,
})
"""Ranges of the :class:`~tract_estimator.core.params.DrivetrainParams` fields; those of
``gear_ratios`` and ``gear_efficiencies`` apply to each entry."""

ROAD_RANGES: Mapping[str, Range] = MappingProxyType({
    'friction_coefficient': Range(0.05, 2.0, '', 'wet ice 0.05-0.1 to racing slicks ~1.8'),
    'grade_percent': Range(-50.0, 50.0, '%', 'the steepest public roads are ~35 %'),
    'rolling_resistance_coefficient': Range(0.0, 0.1, '', 'tires on concrete 0.01, on '
                                            'gravel 0.02, in mud ~0.1; 0 neglects it'),
    'air_density_kgpm3': Range(0.0, 2.0, 'kg/m^3', '1.225 at sea level, ~0.7 at 5000 m; '
                               '0 neglects drag'),
})
"""Ranges of the :class:`~tract_estimator.core.params.RoadParams` fields."""

_TIMEOUT = Range(1.0e-3, 3600.0, 's', 'one period at 1 kHz to an hour')

ESTIMATOR_RANGES: Mapping[str, Range] = MappingProxyType({
    'engine_torque_timeout_s': _TIMEOUT,
    'gear_timeout_s': _TIMEOUT,
    'wheel_speeds_timeout_s': _TIMEOUT,
    'fallback_torque_cap_nm': Range(-1.0e5, 1.0e5, 'N m', 'within the largest plausible '
                                    'torque; 0 asks for no torque, negative for braking'),
    'max_abs_torque_nm': Range(1.0, 1.0e5, 'N m', 'a small motor to a mining-truck engine '
                               '(~1e4 N m) with a margin'),
    'max_abs_wheel_speed_radps': Range(1.0, 1.0e4, 'rad/s', '500 rad/s is 580 km/h on a '
                                       '0.32 m tire; 1e4 is beyond any vehicle'),
    'slip_speed_floor_mps': Range(0.01, 10.0, 'm/s', 'walking pace 0.5 m/s is typical; the '
                                  'slip ratio divides by it at standstill'),
    'max_future_s': Range(1.0e-3, 60.0, 's', 'how far a torque or gear stamp may lead the '
                          'newest wheel speeds, and how far wheel-speed stamps may step back '
                          'before it counts as a clock jump'),
})
"""Ranges of the :class:`~tract_estimator.runtime.EstimatorSettings` fields (the ``estimator.*``
parameters); they live here, with the others, so that one table holds every range."""
