"""The ``estimator.*`` parameters: one table for the node's declarations and for offline tools.

Each field of :class:`tract_estimator.runtime.EstimatorSettings` is a DOUBLE parameter
``estimator.<field>`` with the dataclass default and its range from
:data:`tract_estimator.core.ranges.ESTIMATOR_RANGES`, and each field of its
:class:`~tract_estimator.core.friction.FrictionSettings` one ``estimator.friction.<field>``
(``estimator.friction.mode`` a STRING, ``online`` or ``fixed``; the ranges of the others
from :data:`~tract_estimator.core.friction.SETTING_RANGES`). The node declares them from
:data:`ESTIMATOR_PARAMETERS`; ``tract replay`` reads them from the same parameter file with
:func:`load_settings`, so an offline replay and the live node run with the same settings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.parameter_schema import (
    ParameterKind,
    ParameterSpec,
    unknown_problem,
    value_problem,
)
from tract_estimator.config.params_file import DEFAULT_NODE_NAME, read_parameter_file
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.friction import SETTING_RANGES, FrictionMode, FrictionSettings
from tract_estimator.core.ranges import ESTIMATOR_RANGES, Range
from tract_estimator.runtime import EstimatorSettings

ESTIMATOR_GROUP = 'estimator'
FRICTION_GROUP = f'{ESTIMATOR_GROUP}.friction'

_DEFAULT_SETTINGS = EstimatorSettings()
_DEFAULT_FRICTION = FrictionSettings()

_DESCRIPTIONS = {
    'engine_torque_timeout_s': 'Largest age of the engine torque before outputs are STALE [s]',
    'gear_timeout_s': 'Largest age of the gear before outputs are STALE [s]',
    'wheel_speeds_timeout_s': 'Largest age of the last accepted wheel speeds, used while the '
                              'latest ones are rejected [s]',
    'fallback_torque_cap_nm': 'Torque cap published while STALE [N m]; 0 asks for no torque',
    'max_abs_torque_nm': 'Largest plausible engine torque magnitude; larger is rejected [N m]',
    'max_abs_wheel_speed_radps': 'Largest plausible wheel speed magnitude; larger is rejected '
                                 '[rad/s]',
    'slip_speed_floor_mps': 'Lowest vehicle speed used as the slip-ratio denominator [m/s]',
    'max_future_s': 'Tolerance for stamps ahead of the newest wheel speeds, and for wheel-speed '
                    'stamps stepping back before it counts as a clock jump [s]',
}

_FRICTION_DESCRIPTIONS = {
    'mode': 'online: estimate the peak friction from the tires (road.friction_coefficient is '
            'the prior); fixed: always road.friction_coefficient',
    'time_constant_s': 'Low-pass time constant of the observed tire forces and of the fast '
                       'filter that detects a tire past its peak [s]',
    'identification_time_constant_s': 'Low-pass time constant of the force ratio a spin '
                                      'identifies the peak from [s]',
    'lower_bound_time_constant_s': 'Low-pass time constant of the force ratio feeding the '
                                   'lower bound [s]',
    'lower_bound_memory_s': 'Time constant over which a force ratio shown is forgotten [s]',
    'peak_memory_s': "Time constant over which a spinning tire's identified peak falls to the "
                     'ratio it still shows [s]',
    'slope_slip_rise': 'Least rise of the slip that can mark a tire as past its peak',
    'peak_slip_growth': 'Relative growth of the slip since the largest force ratio of its '
                        'run-up that marks the peak as passed',
    'min_peak_slip': 'Slip below which a tire never counts as past its peak',
    'peak_slip': 'Slip above which a tire counts as past its peak whatever its force does',
    'settle_s': 'Time after a sudden drop of friction during which the estimate only falls [s]',
    'detection_hold_s': 'How long the signs of a passed peak must hold before a tire counts '
                        'as past it [s]',
    'peak_reserve': 'Share of an identified peak kept in reserve: the limit and cap use the '
                    'identified peak times (1 - peak_reserve)',
    'relax_below_utilization': 'Utilization below which the tires count as unexcited and the '
                               'estimate relaxes to the prior',
    'relaxation_hold_m': 'Distance travelled with unexcited tires after the last evidence '
                         'before the estimate starts to relax to the prior [m]',
    'relaxation_time_s': 'Time constant of the return to the prior while unexcited [s]',
    'prior_std': '1-sigma of the prior road.friction_coefficient',
    'peak_relative_std': '1-sigma of an identified peak, relative to it',
    'max_gap_s': 'Longest gap between wheel-speed samples the tire-force observer bridges [s]',
}
_UNITS = {'_s': 's', '_m': 'm'}
_FRICTION_RANGES = {
    name: Range(low, high, next((unit for suffix, unit in _UNITS.items()
                                 if name.endswith(suffix)), ''),
                'a tuning of the online friction estimate (core/friction.py)')
    for name, low, high in SETTING_RANGES}

ESTIMATOR_PARAMETERS: tuple[ParameterSpec, ...] = (
    *(ParameterSpec(f'{ESTIMATOR_GROUP}.{item.name}', ParameterKind.DOUBLE,
                    float(getattr(_DEFAULT_SETTINGS, item.name)),
                    _DESCRIPTIONS[item.name], required=False,
                    range=ESTIMATOR_RANGES[item.name])
      for item in fields(EstimatorSettings) if item.name != 'friction'),
    ParameterSpec(f'{FRICTION_GROUP}.mode', ParameterKind.STRING, _DEFAULT_FRICTION.mode.value,
                  _FRICTION_DESCRIPTIONS['mode'], required=False,
                  choices=tuple(mode.value for mode in FrictionMode)),
    *(ParameterSpec(f'{FRICTION_GROUP}.{item.name}', ParameterKind.DOUBLE,
                    float(getattr(_DEFAULT_FRICTION, item.name)),
                    _FRICTION_DESCRIPTIONS[item.name], required=False,
                    range=_FRICTION_RANGES[item.name])
      for item in fields(FrictionSettings) if item.name != 'mode'),
)
"""One parameter per :class:`EstimatorSettings` and :class:`FrictionSettings` field, defaults
from the dataclasses."""


def settings_from_flat(flat: Mapping[str, object], *,
                       source: str | None = None) -> EstimatorSettings:
    """Build validated EstimatorSettings from dotted-name parameters.

    Keys outside the ``estimator`` group are ignored; missing ones take their defaults. A value
    that is not a floating-point number (rcl refuses an integer for a double parameter too), an
    unknown ``estimator.*`` key, and a value out of range are problems. Raises ParameterError
    (ParameterFileError when ``source`` is given) listing every problem.
    """
    specs = {spec.name: spec for spec in ESTIMATOR_PARAMETERS}
    problems = [unknown_problem(name, ESTIMATOR_PARAMETERS) for name in flat
                if name.split('.', 1)[0] == ESTIMATOR_GROUP and name not in specs]
    values: dict[str, Any] = {}
    friction: dict[str, Any] = {}
    for name, spec in specs.items():
        value = flat.get(name, spec.default)
        target, key = ((friction, name.rsplit('.', 1)[1]) if name.startswith(f'{FRICTION_GROUP}.')
                       else (values, name.split('.', 1)[1]))
        # The type here; the ranges are the settings' problems(), below.
        problem = value_problem(replace(spec, range=None), value)
        if problem:
            problems.append(problem)
        else:
            target[key] = FrictionMode(str(value)) if spec.kind is ParameterKind.STRING else value
    settings = EstimatorSettings(**values, friction=FrictionSettings(**friction))
    problems.extend(settings.problems(ESTIMATOR_GROUP))
    if problems:
        error_type = ParameterFileError if source else ParameterError
        raise error_type(problems, source=source)
    return settings


def load_settings(path: str | Path, *, node_name: str = DEFAULT_NODE_NAME,
                  namespace: str | None = None) -> EstimatorSettings:
    """Read the ``estimator.*`` parameters a ROS parameter file gives the node.

    Raises ParameterFileError naming the file and listing every problem.
    """
    flat = read_parameter_file(path, node_name=node_name, namespace=namespace)
    return settings_from_flat(flat, source=str(path))
