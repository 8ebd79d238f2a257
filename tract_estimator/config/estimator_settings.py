"""The ``estimator.*`` parameters: one table for the node's declarations and for offline tools.

Each field of :class:`tract_estimator.runtime.EstimatorSettings` is a DOUBLE parameter
``estimator.<field>`` with the dataclass default. The node declares them from
:data:`ESTIMATOR_PARAMETERS`; ``tract replay`` reads them from the same parameter file with
:func:`load_settings`, so an offline replay and the live node run with the same settings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.parameter_schema import ParameterKind, ParameterSpec
from tract_estimator.config.params_file import DEFAULT_NODE_NAME, read_parameter_file
from tract_estimator.core.errors import ParameterError
from tract_estimator.runtime import EstimatorSettings

ESTIMATOR_GROUP = 'estimator'

_DEFAULT_SETTINGS = EstimatorSettings()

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
}

ESTIMATOR_PARAMETERS: tuple[ParameterSpec, ...] = tuple(
    ParameterSpec(f'{ESTIMATOR_GROUP}.{item.name}', ParameterKind.DOUBLE,
                  float(getattr(_DEFAULT_SETTINGS, item.name)),
                  _DESCRIPTIONS[item.name], required=False)
    for item in fields(EstimatorSettings))
"""One DOUBLE parameter per :class:`EstimatorSettings` field, defaults from the dataclass."""


def settings_from_flat(flat: Mapping[str, object], *,
                       source: str | None = None) -> EstimatorSettings:
    """Build validated EstimatorSettings from dotted-name parameters.

    Keys outside the ``estimator`` group are ignored; missing ones take their defaults. A value
    that is not a floating-point number (rcl refuses an integer for a double parameter too), an
    unknown ``estimator.*`` key, and a value out of range are problems. Raises ParameterError
    (ParameterFileError when ``source`` is given) listing every problem.
    """
    specs = {spec.name: spec for spec in ESTIMATOR_PARAMETERS}
    problems = [f'{name}: unknown parameter; {ESTIMATOR_GROUP} has: '
                f'{", ".join(spec.split(".", 1)[1] for spec in specs)}'
                for name in flat
                if name.split('.', 1)[0] == ESTIMATOR_GROUP and name not in specs]
    values: dict[str, float] = {}
    for name, spec in specs.items():
        value = flat.get(name, spec.default)
        if isinstance(value, float):
            values[name.split('.', 1)[1]] = value
        elif isinstance(value, int) and not isinstance(value, bool):
            problems.append(f'{name} = {value!r}: must be a floating-point number '
                            f'(write {value}.0: ROS parameters are typed)')
        else:
            problems.append(f'{name} = {value!r}: must be a floating-point number')
    settings = EstimatorSettings(**values)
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
