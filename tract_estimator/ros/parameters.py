"""The node's ROS parameters: declaration with descriptors, reading, and validation.

The physics parameters come from :data:`tract_estimator.config.parameter_schema.PHYSICS_PARAMETERS`
(the same table the YAML loader uses), ``estimator.*`` from
:data:`tract_estimator.config.estimator_settings.ESTIMATOR_PARAMETERS` and ``inputs.*`` from
:data:`tract_estimator.config.inputs.INPUT_PARAMETERS` (the tables ``tract replay`` reads); the
node adds ``diagnostics.*`` and ``use_example_vehicle``. Every number has its range
from :mod:`tract_estimator.core.ranges` in its descriptor, so rclpy itself refuses a value
outside it, with its reason; the problems found at start-up have the ``tract`` commands' words.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from tract_estimator.config.estimator_settings import ESTIMATOR_PARAMETERS, settings_from_flat
from tract_estimator.config.inputs import INPUT_PARAMETERS, InputsConfig, inputs_from_flat
from tract_estimator.config.parameter_schema import (
    PHYSICS_GROUPS,
    PHYSICS_PARAMETERS,
    ParameterKind,
    ParameterSpec,
    missing_problems,
    unknown_problem,
    value_problem,
)
from tract_estimator.config.params_file import params_from_flat
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.ranges import Range
from tract_estimator.runtime import EstimatorSettings

if TYPE_CHECKING:
    from rclpy.node import Node

    from tract_estimator.core.params import TractionParams

DIAGNOSTICS_PERIOD = ParameterSpec(
    'diagnostics.period_s', ParameterKind.DOUBLE, 1.0,
    'Period of the /diagnostics report [s] (node clock: sim time when use_sim_time)',
    required=False, range=Range(0.01, 3600.0, 's', '100 reports a second to one an hour'))
DIAGNOSTICS_HARDWARE_ID = ParameterSpec(
    'diagnostics.hardware_id', ParameterKind.STRING, '',
    "hardware_id of the diagnostic status; '' uses the node's fully-qualified name",
    required=False)
USE_EXAMPLE_VEHICLE = ParameterSpec(
    'use_example_vehicle', ParameterKind.BOOL, False,
    'Run with the built-in example car of docs/interfaces.md (1500 kg, rwd) for every vehicle, '
    'drivetrain and road key not given; without it a missing key stops the node at start-up',
    required=False, read_only=True)

NODE_PARAMETERS: tuple[ParameterSpec, ...] = (
    *PHYSICS_PARAMETERS, *ESTIMATOR_PARAMETERS, *INPUT_PARAMETERS, DIAGNOSTICS_PERIOD,
    DIAGNOSTICS_HARDWARE_ID, USE_EXAMPLE_VEHICLE)
"""Every parameter the node declares, in the order ``--help`` lists them."""

EXAMPLE_VEHICLE_HINT = (f'start with -p {USE_EXAMPLE_VEHICLE.name}:=true to run the built-in '
                        'example car for the missing keys')
"""What the node adds to its start-up error when vehicle or drivetrain keys are missing."""

NODE_GROUPS = (*PHYSICS_GROUPS, 'estimator', 'inputs', 'diagnostics')
"""Top-level groups whose every key must be a declared parameter."""

_TYPES = {
    ParameterKind.BOOL: ParameterType.PARAMETER_BOOL,
    ParameterKind.DOUBLE: ParameterType.PARAMETER_DOUBLE,
    ParameterKind.DOUBLE_ARRAY: ParameterType.PARAMETER_DOUBLE_ARRAY,
    ParameterKind.STRING: ParameterType.PARAMETER_STRING,
    ParameterKind.STRING_ARRAY: ParameterType.PARAMETER_STRING_ARRAY,
    ParameterKind.INTEGER_ARRAY: ParameterType.PARAMETER_INTEGER_ARRAY,
}


@dataclass(frozen=True, slots=True)
class NodeConfiguration:
    """A validated configuration of the node.

    Attributes:
        params: Vehicle, drivetrain and road.
        settings: How the estimator treats its inputs.
        inputs: Each input's topic, type and conversion.
        diagnostics_period_s: Period of the diagnostics report [s].
        hardware_id: hardware_id of the diagnostic status ('' for the node's name).
    """

    params: TractionParams
    settings: EstimatorSettings
    inputs: InputsConfig
    diagnostics_period_s: float
    hardware_id: str


class ConfigurationError(ParameterError):
    """Parameters the node cannot run with; ``problems`` names each one."""


def constraint(spec: ParameterSpec) -> str:
    """What a parameter's value must be, with the reason: range or choices ('' if free)."""
    if spec.range is not None:
        each = 'each entry ' if spec.kind is ParameterKind.DOUBLE_ARRAY else ''
        return f'{each}{spec.range.constraint}'
    if spec.choices:
        return f'one of: {", ".join(spec.choices)}'
    return 'read only: set at start-up' if spec.read_only else ''


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of one parameter: description, type, range or choices.

    The ``floating_point_range`` of a DOUBLE is what rclpy checks before any callback, so an
    out-of-range update is refused by rclpy with its own reason; the range of each entry of a
    DOUBLE_ARRAY (which rclpy cannot check) is the node's validation's to refuse.
    """
    result = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind],
                                 description=spec.description,
                                 additional_constraints=constraint(spec),
                                 read_only=spec.read_only)
    if spec.range is not None and spec.kind is ParameterKind.DOUBLE:
        result.floating_point_range = [FloatingPointRange(
            from_value=spec.range.low, to_value=spec.range.high, step=0.0)]
    return result


def _default_value(spec: ParameterSpec) -> bool | float | str | list[float | str | int]:
    if isinstance(spec.default, tuple):
        return list(spec.default)
    return spec.default


def plain_value(value: object) -> object:
    """A parameter value as the config layer expects it: arrays become lists."""
    if isinstance(value, str | bytes):
        return value
    if isinstance(value, Iterable):
        return list(value)
    return value


def declare_node_parameters(node: Node) -> list[str]:
    """Declare every parameter of :data:`NODE_PARAMETERS` on ``node``; return the problems.

    A parameter whose override (from ``--params-file`` or ``-p``) has the wrong type, lies
    outside its range or has no value at all (``gear_ratios: []``) is declared with its default
    instead, and reported. So is an override in one of the node's groups that names no
    parameter, since rcl ignores it silently; and, unless ``use_example_vehicle`` is true,
    every required vehicle and drivetrain parameter the overrides do not set. The problems have
    the ``tract`` commands' words.
    """
    overrides = given_parameters(node)
    problems: list[str] = []
    for spec in NODE_PARAMETERS:
        try:
            node.declare_parameter(spec.name, _default_value(spec), descriptor(spec))
            declared = node.get_parameter_or(spec.name)
        except (InvalidParameterTypeException, InvalidParameterValueException, ValueError) as err:
            given = overrides[spec.name].value if spec.name in overrides else None
            problems.append(_override_problem(spec, given, err))
            node.declare_parameter(spec.name, _default_value(spec), descriptor(spec),
                                   ignore_override=True)
            continue
        if declared.type_ is Parameter.Type.NOT_SET:
            # rcl gives an empty sequence no type and no value: the parameter stays unset.
            problems.append(_override_problem(spec, [], None))
            node.undeclare_parameter(spec.name)
            node.declare_parameter(spec.name, _default_value(spec), descriptor(spec),
                                   ignore_override=True)
    known = {spec.name for spec in NODE_PARAMETERS}
    problems.extend(unknown_problem(name, NODE_PARAMETERS) for name in sorted(overrides)
                    if name.split('.', 1)[0] in NODE_GROUPS and name not in known)
    if node.get_parameter(USE_EXAMPLE_VEHICLE.name).value is not True:
        problems.extend(missing_problems(overrides, PHYSICS_PARAMETERS))
    return problems


OVERRIDES_ATTRIBUTE = '_parameter_overrides'
"""rclpy's private ``Node`` attribute holding the overrides (rclpy 7.1.6); no public API has
them. :func:`given_parameters` is the package's only reader of it."""


class RclpyChangedError(RuntimeError):
    """rclpy no longer keeps what :func:`given_parameters` reads (an rclpy upgrade)."""


def given_parameters(node: Node) -> Mapping[str, Parameter]:
    """The overrides ``node`` was started with (``--params-file``, ``-p``), by name.

    rclpy keeps them only in a private attribute; without them a typo in the file (say
    ``vehicle.mass``) would silently leave the default in force. Raises RclpyChangedError, naming
    rclpy's version, if the attribute is gone or changed its type (an rclpy upgrade), rather
    than let every key pass unchecked.
    """
    overrides = getattr(node, OVERRIDES_ATTRIBUTE, None)
    if not isinstance(overrides, Mapping) or not all(
            isinstance(value, Parameter) for value in overrides.values()):
        raise RclpyChangedError(
            f'rclpy {_rclpy_version()}: Node.{OVERRIDES_ATTRIBUTE} is not a mapping of '
            f'Parameter (found {type(overrides).__name__}); tract_estimator reads the start-up '
            'overrides from it to refuse unknown and missing keys (ros/parameters.py)')
    return overrides


def _rclpy_version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    for distribution in ('ros-jazzy-rclpy', 'rclpy'):
        try:
            return version(distribution)
        except PackageNotFoundError:
            continue
    return '(version unknown)'


def _override_problem(spec: ParameterSpec, given: object, err: Exception | None) -> str:
    value = plain_value(given)
    return value_problem(spec, value) or f'{spec.name} = {value!r}: {err}'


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
    inputs: InputsConfig | None = None
    try:
        inputs = inputs_from_flat({name: plain_value(value) for name, value in flat.items()})
    except ParameterError as err:
        problems.extend(err.problems)
    period = flat.get(DIAGNOSTICS_PERIOD.name, DIAGNOSTICS_PERIOD.default)
    period_problem = value_problem(DIAGNOSTICS_PERIOD, period)
    if period_problem:
        problems.append(period_problem)
    hardware_id = flat.get(DIAGNOSTICS_HARDWARE_ID.name, '')
    if (problems or params is None or settings is None or inputs is None
            or not isinstance(period, float)):
        raise ConfigurationError(problems)
    return NodeConfiguration(params=params, settings=settings, inputs=inputs,
                             diagnostics_period_s=period, hardware_id=str(hardware_id))


def current_parameters(node: Node) -> dict[str, object]:
    """The node's current values of every parameter of :data:`NODE_PARAMETERS`."""
    return {spec.name: plain_value(node.get_parameter(spec.name).value)
            for spec in NODE_PARAMETERS}


def usage_lines() -> list[str]:
    """Lines per parameter, ``name (type, default): description`` and its constraint."""
    lines = []
    for spec in NODE_PARAMETERS:
        default = (list(spec.default) if isinstance(spec.default, tuple) else spec.default)
        given = f'required; example car {default!r}' if spec.required else f'default {default!r}'
        lines.append(f'  {spec.name} ({spec.kind}, {given}): {spec.description}')
        if constraint(spec):
            lines.append(f'      {constraint(spec)}')
    return lines
