"""Parameter declarations: descriptors, ranges, choices, unknown names, validation."""

from __future__ import annotations

from dataclasses import fields

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from tract_estimator.config.estimator_settings import ESTIMATOR_PARAMETERS
from tract_estimator.config.parameter_schema import (
    PHYSICS_PARAMETERS,
    ParameterKind,
    ParameterSpec,
)
from tract_estimator.core.friction import FrictionSettings
from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.ros.parameters import (
    NODE_PARAMETERS,
    ConfigurationError,
    configuration_from_flat,
    descriptor,
)
from tract_estimator.runtime import EstimatorSettings

from .harness import RWD_CONFIG, Ros


def test_node_declares_every_estimator_parameter() -> None:
    """The node declares every estimator.* parameter of the shared table, friction included."""
    names = {spec.name for spec in NODE_PARAMETERS}
    assert {spec.name for spec in ESTIMATOR_PARAMETERS} <= names
    assert len(ESTIMATOR_PARAMETERS) == len(fields(EstimatorSettings)) - 1 + len(
        fields(FrictionSettings))
    mode = next(spec for spec in ESTIMATOR_PARAMETERS if spec.name == 'estimator.friction.mode')
    assert descriptor(mode).additional_constraints == 'one of: online, fixed'
    for spec in ESTIMATOR_PARAMETERS:
        if spec.name.startswith('estimator.friction.') and spec.kind is ParameterKind.DOUBLE:
            [bounds] = descriptor(spec).floating_point_range
            assert isinstance(spec.default, float)
            assert bounds.from_value <= spec.default <= bounds.to_value


@pytest.mark.parametrize('spec', PHYSICS_PARAMETERS, ids=lambda spec: spec.name)
def test_descriptor_carries_range_and_choices(spec: ParameterSpec) -> None:
    """Each physics parameter's descriptor has its description, range and choices."""
    result = descriptor(spec)
    assert result.description == spec.description
    if spec.range is not None:
        [bounds] = result.floating_point_range
        assert (bounds.from_value, bounds.to_value) == spec.range
    for choice in spec.choices:
        assert choice in result.additional_constraints


def test_node_declares_every_parameter_with_its_descriptor(ros: Ros) -> None:
    """The running node describes every parameter with the schema's type and description."""
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG)])
    node = TractEstimatorNode(context=ros.context)
    try:
        described = node.describe_parameters([spec.name for spec in NODE_PARAMETERS])
        for spec, actual in zip(NODE_PARAMETERS, described, strict=True):
            assert actual.description == spec.description
        types = {item.name: item.type for item in described}
        assert types['drivetrain.gear_ratios'] == ParameterType.PARAMETER_DOUBLE_ARRAY
        assert types['drivetrain.layout'] == ParameterType.PARAMETER_STRING
        assert node.get_parameter('vehicle.mass_kg').value == pytest.approx(1791.69)
    finally:
        node.destroy_node()


def test_constructor_lists_every_problem(ros: Ros) -> None:
    """Bad overrides raise ConfigurationError naming each parameter (type, range, unknown)."""
    ros.init()
    overrides = [Parameter('vehicle.mass_kg', value=1500),
                 Parameter('road.friction_coefficient', value=2.5),
                 Parameter('estimator.gear_timeout_s', value=0.0),
                 Parameter('road.mu', value=0.5)]
    with pytest.raises(ConfigurationError) as caught:
        TractEstimatorNode(context=ros.context, parameter_overrides=overrides)
    text = str(caught.value)
    for name in ('vehicle.mass_kg', 'road.friction_coefficient', 'estimator.gear_timeout_s',
                 'road.mu: unknown parameter'):
        assert name in text


def test_configuration_rejects_cross_parameter_problems() -> None:
    """A CG behind the rear axle is refused by the core's checks, named in the problems."""
    flat = {spec.name: spec.default for spec in NODE_PARAMETERS}
    flat['vehicle.cg_to_front_axle_m'] = 4.0
    with pytest.raises(ConfigurationError) as caught:
        configuration_from_flat(flat)
    assert any('cg_to_front_axle_m' in problem for problem in caught.value.problems)
