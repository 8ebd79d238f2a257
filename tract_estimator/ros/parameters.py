"""The node's ROS parameters: declaration with descriptors, reading, and validation.

The physics parameters come from :data:`tract_estimator.config.parameter_schema.PHYSICS_PARAMETERS`
(the same table the YAML loader uses) and ``estimator.*`` from
:data:`tract_estimator.config.estimator_settings.ESTIMATOR_PARAMETERS` (the table ``tract replay``
reads); the node adds ``diagnostics.*``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from tract_estimator.config.estimator_settings import ESTIMATOR_PARAMETERS, settings_from_flat
from tract_estimator.config.parameter_schema import (
    PHYSICS_GROUPS,
    PHYSICS_PARAMETERS,
    ParameterKind,
    ParameterSpec,
)
from tract_estimator.config.params_file import params_from_flat
from tract_estimator.core.errors import ParameterError
from tract_estimator.runtime import EstimatorSettings

if TYPE_CHECKING:
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from tract_estimator.core.params import TractionParams

DIAGNOSTICS_PERIOD = ParameterSpec(
    'diagnostics.period_s', ParameterKind.DOUBLE, 1.0,
    'Period of the /diagnostics report [s] (node clock: sim time when use_sim_time)',
    required=False, range=(0.01, 3600.0))
DIAGNOSTICS_HARDWARE_ID = ParameterSpec(
    'diagnostics.hardware_id', ParameterKind.STRING, '',
    "hardware_id of the diagnostic status; '' uses the node's fully-qualified name",
    required=False)

NODE_PARAMETERS: tuple[ParameterSpec, ...] = (
    *PHYSICS_PARAMETERS, *ESTIMATOR_PARAMETERS, DIAGNOSTICS_PERIOD, DIAGNOSTICS_HARDWARE_ID)
"""Every parameter the node declares, in the order ``--help`` lists them."""

NODE_GROUPS = (*PHYSICS_GROUPS, 'estimator', 'diagnostics')
"""Top-level groups whose every key must be a declared parameter."""

_TYPES = {
    ParameterKind.DOUBLE: ParameterType.PARAMETER_DOUBLE,
    ParameterKind.DOUBLE_ARRAY: ParameterType.PARAMETER_DOUBLE_ARRAY,
    ParameterKind.STRING: ParameterType.PARAMETER_STRING,
}


@dataclass(frozen=True, slots=True)
class NodeConfiguration:
    """A validated configuration of the node.

    Attributes:
        params: Vehicle, drivetrain and road.
        settings: How the estimator treats its inputs.
        diagnostics_period_s: Period of the diagnostics report [s].
        hardware_id: hardware_id of the diagnostic status ('' for the node's name).
    """

    params: TractionParams
    settings: EstimatorSettings
    diagnostics_period_s: float
    hardware_id: str


class ConfigurationError(ParameterError):
    """Parameters the node cannot run with; ``problems`` names each one."""


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of one parameter: description, type, range or choices."""
    result = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind],
                                 description=spec.description)
    if spec.range is not None:
        low, high = spec.range
        result.floating_point_range = [FloatingPointRange(from_value=low, to_value=high,
                                                          step=0.0)]
    if spec.choices:
        result.additional_constraints = f'one of: {", ".join(spec.choices)}'
    return result


def _default_value(spec: ParameterSpec) -> float | str | list[float]:
    if isinstance(spec.default, tuple):
        return [float(item) for item in spec.default]
    return spec.default


def plain_value(value: object) -> object:
    """A parameter value as params_from_flat expects it: arrays become lists of floats."""
    if isinstance(value, str | bytes):
        return value
    if isinstance(value, Iterable):
        return list(value)
    return value


def declare_node_parameters(node: Node) -> list[str]:
    """Declare every parameter of :data:`NODE_PARAMETERS` on ``node``; return the problems.

    A parameter whose override (from ``--params-file`` or ``-p``) has the wrong type or lies
    outside its range is declared with its default instead, and reported. An override in one
    of the node's groups that names no parameter is reported too, since rcl ignores it silently.
    """
    # rclpy keeps the overrides only in this attribute; without it a typo in the file (say
    # vehicle.mass) would silently leave the default in force.
    overrides: Mapping[str, Parameter] = getattr(node, '_parameter_overrides', {})
    problems: list[str] = []
    for spec in NODE_PARAMETERS:
        try:
            node.declare_parameter(spec.name, _default_value(spec), descriptor(spec))
        except (InvalidParameterTypeException, InvalidParameterValueException) as err:
            given = overrides[spec.name].value if spec.name in overrides else None
            problems.append(_override_problem(spec, given, err))
            node.declare_parameter(spec.name, _default_value(spec), descriptor(spec),
                                   ignore_override=True)
    known = {spec.name for spec in NODE_PARAMETERS}
    for name in sorted(overrides):
        if name.split('.', 1)[0] in NODE_GROUPS and name not in known:
            problems.append(f'{name}: unknown parameter')
    return problems


def _override_problem(spec: ParameterSpec, given: object, err: Exception) -> str:
    value = plain_value(given)
    if isinstance(err, InvalidParameterTypeException):
        hint = ' (write it with a decimal point: ROS parameters are typed)' if (
            spec.kind is ParameterKind.DOUBLE and isinstance(value, int)) else ''
        return f'{spec.name} = {value!r}: must be of type {spec.kind}{hint}'
    if spec.range is not None:
        low, high = spec.range
        return f'{spec.name} = {value!r}: must lie in [{low:g}, {high:g}]'
    return f'{spec.name} = {value!r}: {err}'


def configuration_from_flat(flat: Mapping[str, object]) -> NodeConfiguration:
    """Validate a complete flat parameter dict; raise ConfigurationError listing every problem."""
    problems: list[str] = []
    params: TractionParams | None = None
    try:
        params = params_from_flat({name: plain_value(value) for name, value in flat.items()},
                                  require_all=False)
    except ParameterError as err:
        problems.extend(err.problems)
    settings: EstimatorSettings | None = None
    try:
        settings = settings_from_flat(flat)
    except ParameterError as err:
        problems.extend(err.problems)
    period = flat.get(DIAGNOSTICS_PERIOD.name, DIAGNOSTICS_PERIOD.default)
    if not (isinstance(period, float) and math.isfinite(period) and period > 0.0):
        problems.append(f'{DIAGNOSTICS_PERIOD.name} = {period!r}: must be a number > 0')
    hardware_id = flat.get(DIAGNOSTICS_HARDWARE_ID.name, '')
    if problems or params is None or settings is None or not isinstance(period, float):
        raise ConfigurationError(problems)
    return NodeConfiguration(params=params, settings=settings, diagnostics_period_s=period,
                             hardware_id=str(hardware_id))


def current_parameters(node: Node) -> dict[str, object]:
    """The node's current values of every parameter of :data:`NODE_PARAMETERS`."""
    return {spec.name: plain_value(node.get_parameter(spec.name).value)
            for spec in NODE_PARAMETERS}


def usage_lines() -> list[str]:
    """One line per parameter, ``name (type, default): description``, for ``--help``."""
    lines = []
    for spec in NODE_PARAMETERS:
        default = (list(spec.default) if isinstance(spec.default, tuple) else spec.default)
        lines.append(f'  {spec.name} ({spec.kind}, default {default!r}): {spec.description}')
    return lines
