"""Parameter declarations: descriptors, ranges, choices, unknown names, validation."""

from __future__ import annotations

import math
import re
from dataclasses import fields
from pathlib import Path

import pytest
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from tract_estimator_msgs.msg import TractionState

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.estimator_settings import ESTIMATOR_PARAMETERS, load_settings
from tract_estimator.config.parameter_schema import (
    PHYSICS_PARAMETERS,
    ParameterKind,
    ParameterSpec,
)
from tract_estimator.config.params_file import load_params
from tract_estimator.core.friction import SETTING_RANGES, FrictionMode, FrictionSettings
from tract_estimator.core.ranges import (
    DRIVETRAIN_RANGES,
    ESTIMATOR_RANGES,
    ROAD_RANGES,
    VEHICLE_RANGES,
)
from tract_estimator.ros.node import TractEstimatorNode, parameter_source, startup_line
from tract_estimator.ros.parameters import (
    NODE_PARAMETERS,
    OVERRIDES_ATTRIBUTE,
    ConfigurationError,
    configuration_from_flat,
    descriptor,
    given_parameters,
)
from tract_estimator.runtime import Estimator, EstimatorSettings, InputName

from .harness import RWD_CONFIG, Probe, Ros, wait_until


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


@pytest.mark.parametrize('spec', NODE_PARAMETERS, ids=lambda spec: spec.name)
def test_descriptor_carries_range_and_choices(spec: ParameterSpec) -> None:
    """Each parameter's descriptor has its description, its range with the reason, choices."""
    result = descriptor(spec)
    assert result.description == spec.description
    if spec.kind is ParameterKind.DOUBLE:
        assert spec.range is not None, f'{spec.name} has no range'
        [bounds] = result.floating_point_range
        assert (bounds.from_value, bounds.to_value) == (spec.range.low, spec.range.high)
    if spec.range is not None:
        assert spec.range.interval in result.additional_constraints
        assert spec.range.why in result.additional_constraints
    for choice in spec.choices:
        assert choice in result.additional_constraints
    assert result.read_only is spec.read_only


def test_every_number_has_the_core_range() -> None:
    """The schema's ranges are the core's tables: one definition of each."""
    tables = {'vehicle': VEHICLE_RANGES, 'drivetrain': DRIVETRAIN_RANGES, 'road': ROAD_RANGES,
              'estimator': ESTIMATOR_RANGES}
    friction = {name: (low, high) for name, low, high in SETTING_RANGES}
    for spec in NODE_PARAMETERS:
        group, _, name = spec.name.partition('.')
        if name.startswith('friction.') and spec.range is not None:
            # The friction estimate's own table (core/friction.py), with units.
            assert (spec.range.low, spec.range.high) == friction[name.split('.', 1)[1]]
        elif group in tables:
            assert spec.range is tables[group].get(name), spec.name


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
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG)])
    overrides = [Parameter('vehicle.mass_kg', value=1500),
                 Parameter('road.friction_coefficient', value=2.5),
                 Parameter('estimator.gear_timeout_s', value=0.0),
                 Parameter('road.mu', value=0.5)]
    with pytest.raises(ConfigurationError) as caught:
        TractEstimatorNode(context=ros.context, parameter_overrides=overrides)
    assert caught.value.problems == [
        'vehicle.mass_kg = 1500: must be a floating-point number (write 1500.0: ROS parameters '
        'are typed)',
        'road.friction_coefficient = 2.5: must be in [0.05, 2]',
        'estimator.gear_timeout_s = 0.0: must be in [0.001, 3600] s',
        'road.mu: unknown parameter; road has: friction_coefficient, grade_percent, '
        'rolling_resistance_coefficient, air_density_kgpm3']


def test_configuration_rejects_cross_parameter_problems() -> None:
    """A CG behind the rear axle is refused by the core's checks, named in the problems."""
    flat = {spec.name: spec.default for spec in NODE_PARAMETERS}
    flat['vehicle.cg_to_front_axle_m'] = 4.0
    with pytest.raises(ConfigurationError) as caught:
        configuration_from_flat(flat)
    assert any('cg_to_front_axle_m' in problem for problem in caught.value.problems)


def _start(ros: Ros, *ros_args: str) -> tuple[TractEstimatorNode, Probe]:
    ros.init(['test', '--ros-args', *ros_args])
    node = TractEstimatorNode(context=ros.context)
    probe = ros.probe()
    ros.spin(node, probe.node)
    assert wait_until(probe.connected), 'probe did not match the node'
    return node, probe


def _ok_output(node: TractEstimatorNode, probe: Probe, stamp_ns: int) -> TractionState:
    """Publish a full set of inputs stamped ``stamp_ns``; the TractionState it gives."""
    stats = node.estimator.stats
    before = stats[InputName.GEAR].received
    probe.publish_inputs(stamp_ns=stamp_ns, torque_nm=150.0, gear=1)
    assert wait_until(lambda: stats[InputName.GEAR].received > before)
    probe.publish_inputs(stamp_ns=stamp_ns, speeds_radps=(24.0, 24.0, 24.0, 24.0))
    return probe.wait_outputs(stamp_ns)[1]


def _call_set(probe: Probe, name: str, value: float) -> SetParametersResult:
    """SetParameters through the service, as `ros2 param set` and `tract param set` do."""
    client = probe.node.create_client(SetParameters, '/tract_estimator/set_parameters')
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert wait_until(future.done), f'no answer to setting {name} = {value!r}'
    result: SetParametersResult = future.result().results[0]
    return result


@pytest.mark.parametrize(('name', 'value'), [
    ('vehicle.tire_radius_m', 1e-200), ('vehicle.tire_radius_m', 1e300),
    ('drivetrain.final_drive_ratio', 1e300), ('vehicle.mass_kg', 5e-324),
    ('vehicle.wheelbase_m', 1e308), ('vehicle.mass_kg', 1e308),
    ('estimator.max_future_s', -1.0), ('diagnostics.period_s', 1e9)])
def test_the_issues_updates_are_refused_and_the_node_runs_on(ros: Ros, name: str,
                                                             value: float) -> None:
    """Each update that once ended the node, or gave NaN with OK, is refused with a reason."""
    node, probe = _start(ros, '--params-file', str(RWD_CONFIG))
    t0_ns = 7_000_000_000_000
    assert _ok_output(node, probe, t0_ns).status == TractionState.STATUS_OK
    result = _call_set(probe, name, value)
    assert not result.successful
    assert name in result.reason and 'out of range' in result.reason
    state = _ok_output(node, probe, t0_ns + 10_000_000)
    assert state.status == TractionState.STATUS_OK
    assert math.isfinite(state.margin) and math.isfinite(state.traction_limit_n)
    assert node._diagnostics.callback_errors == 0


def test_a_gear_ratio_out_of_range_is_refused_in_the_clis_words(ros: Ros) -> None:
    """Array entries, which rclpy cannot check, are refused by the node in the CLI's words."""
    node, _probe = _start(ros, '--params-file', str(RWD_CONFIG))
    result = node.set_parameters_atomically([
        Parameter('drivetrain.gear_ratios', value=[3.5, 1e-200]),
        Parameter('drivetrain.gear_efficiencies', value=[0.95, 0.95])])
    assert not result.successful
    assert result.reason == 'drivetrain.gear_ratios[1] = 1e-200: must be in [0.05, 50]'


def test_an_exception_applying_an_update_leaves_the_old_configuration(
        ros: Ros, monkeypatch: pytest.MonkeyPatch) -> None:
    """A post-set callback that raises never ends the node: counted, and the old mu stays."""
    node, probe = _start(ros, '--params-file', str(RWD_CONFIG))
    t0_ns = 8_000_000_000_000

    def broken(*_arguments: object, **_keywords: object) -> None:
        raise ZeroDivisionError('as driveline.rotating_mass_kg raised for a 1e-200 m tire')

    monkeypatch.setattr(Estimator, 'reconfigure', broken)
    result = _call_set(probe, 'road.friction_coefficient', 0.3)
    assert result.successful  # rclpy stored it before the post-set callback ran
    state = _ok_output(node, probe, t0_ns)
    assert state.status == TractionState.STATUS_OK
    assert state.friction_coefficient == pytest.approx(0.62)
    assert node._diagnostics.callback_errors == 1


def _cli_problems(tmp_path: Path, text: str) -> list[str]:
    """What the CLI's reader finds in ``text``: the physics, then the estimator.* settings."""
    path = tmp_path / 'cli.yaml'
    path.write_text(text, encoding='utf-8')
    problems = []
    for load in (load_params, load_settings):
        try:
            load(path)
        except ParameterFileError as err:
            problems.extend(err.problems)
    assert problems, 'the CLI accepts the file'
    return problems


def _node_problems(ros: Ros, tmp_path: Path, text: str) -> list[str]:
    path = tmp_path / 'node.yaml'
    path.write_text(text, encoding='utf-8')
    ros.init(['test', '--ros-args', '--params-file', str(path)])
    with pytest.raises(ConfigurationError) as caught:
        TractEstimatorNode(context=ros.context)
    return caught.value.problems


def test_without_a_file_every_required_key_is_listed_as_the_cli_does(
        ros: Ros, tmp_path: Path) -> None:
    """No parameter file: no silent example car; the missing keys in the CLI's words."""
    ros.init(['test'])
    with pytest.raises(ConfigurationError) as caught:
        TractEstimatorNode(context=ros.context)
    cli = _cli_problems(tmp_path, '/**:\n  ros__parameters:\n    estimator:\n'
                                  '      gear_timeout_s: 1.0\n')
    assert caught.value.problems == cli
    assert [line.split(':', 1)[0] for line in cli] == [
        spec.name for spec in PHYSICS_PARAMETERS if spec.required]


def test_missing_drivetrain_keys_are_listed(ros: Ros, tmp_path: Path) -> None:
    """A file with the vehicle but no drivetrain names exactly the drivetrain keys."""
    text = RWD_CONFIG.read_text(encoding='utf-8')
    without = re.sub(r'    drivetrain:\n(      .*\n)+', '', text)
    assert without != text
    problems = _node_problems(ros, tmp_path, without)
    assert problems == _cli_problems(tmp_path, without)
    assert problems and all(line.startswith('drivetrain.') and ': missing (' in line
                            for line in problems)


@pytest.mark.parametrize(('old', 'new'), [
    ('mass_kg: 1791.69', 'mass_kg: 1791.69\n      mass: 12.0'),
    ('gear_timeout_s: 1.0', 'gear_timeout_s: 1.0\n      gear_timout_s: 1.0'),
    ('gear_ratios: [3.5, 2.14, 1.36, 1.0, 0.78]', 'gear_ratios: []'),
    ('mass_kg: 1791.69', 'mass_kg: 5e-324'),
    ('mass_kg: 1791.69', 'mass_kg: 1.0e308'),
    ('tire_radius_m: 0.3302', 'tire_radius_m: 1e-200'),
    ('mass_kg: 1791.69', 'mass_kg: 1792'),
])
def test_file_problems_have_the_clis_words(ros: Ros, tmp_path: Path, old: str,
                                            new: str) -> None:
    """Unknown keys (listing the valid ones), [] and out-of-range values: as the CLI says."""
    text = RWD_CONFIG.read_text(encoding='utf-8')
    if 'gear_timeout_s' in old:
        text += '    estimator:\n      gear_timeout_s: 1.0\n'
    assert old in text
    text = text.replace(old, new)
    node = _node_problems(ros, tmp_path, text)
    cli = _cli_problems(tmp_path, text)
    assert node == cli, (node, cli)
    if 'mass: 12.0' in new:
        assert node == ['vehicle.mass: unknown parameter; vehicle has: mass_kg, wheelbase_m, '
                        'cg_to_front_axle_m, cg_height_m, track_front_m, track_rear_m, '
                        'tire_radius_m, roll_stiffness_front_nm_per_rad, '
                        'roll_stiffness_rear_nm_per_rad, wheel_inertia_kgm2, drag_area_m2, '
                        'pitch_frequency_hz, pitch_damping_ratio']


def test_the_example_car_only_when_asked(ros: Ros) -> None:
    """use_example_vehicle:=true runs the interfaces.md car, and it cannot be turned off live."""
    node, _probe = _start(ros, '-p', 'use_example_vehicle:=true')
    assert node.estimator.params.vehicle.mass_kg == 1500.0
    assert node._example_keys()[:2] == ['vehicle.mass_kg', 'vehicle.wheelbase_m']
    [result] = node.set_parameters([Parameter('use_example_vehicle', value=False)])
    assert not result.successful and 'read-only' in result.reason


def test_the_startup_line_names_vehicle_layout_friction_and_source() -> None:
    """One line: mass, layout with axle and differential, gears, friction, where it came from."""
    line = startup_line('/car1/tract_estimator', load_params(RWD_CONFIG),
                        'config/gillespie_rwd.yaml and 1 -p override')
    assert line == (
        '/car1/tract_estimator: vehicle 1791.69 kg, rwd (rear solid axle, open differential), '
        '5 gears, tire radius 0.3302 m; friction estimated online from prior mu 0.62 '
        '(estimator.friction.mode online); parameters from config/gillespie_rwd.yaml and 1 -p '
        'override')
    fixed = startup_line('/x', load_params(RWD_CONFIG), 'a.yaml', friction_mode=FrictionMode.FIXED,
                         example_keys=['vehicle.drag_area_m2'])
    assert fixed.endswith('friction fixed at mu 0.62 (estimator.friction.mode fixed); parameters '
                          'from a.yaml; the built-in example car (use_example_vehicle) for 1 keys '
                          'not given')
    assert parameter_source(['x', '--ros-args', '--params-file', 'a.yaml', '-p', 'b:=1', '-p',
                             'c:=2']) == 'a.yaml and 2 -p overrides'
    assert parameter_source(['x']) == 'no parameter file'


def test_a_second_node_of_the_same_name_is_seen(ros: Ros) -> None:
    """Two nodes named /tract_estimator on one graph: each counts both."""
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG)])
    first = TractEstimatorNode(context=ros.context)
    second = TractEstimatorNode(context=ros.context)
    other = TractEstimatorNode(context=ros.context, node_name='other_estimator')
    ros.spin(first, second, other)
    assert wait_until(lambda: first.same_name_count() == 2)
    assert second.same_name_count() == 2
    assert other.same_name_count() == 1


def test_given_parameters_reads_the_start_up_overrides(ros: Ros) -> None:
    """The file's and -p's values, by name: what rclpy's private attribute holds today."""
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG),
              '-p', 'vehicle.mass_kg:=1234.5'])
    node = Node('given_parameters_probe', context=ros.context,
                allow_undeclared_parameters=False)
    try:
        given = given_parameters(node)
        assert given['vehicle.mass_kg'].value == 1234.5
        assert given['vehicle.mass_kg'].type_ == Parameter.Type.DOUBLE
        assert 'drivetrain.layout' in given
    finally:
        node.destroy_node()


def test_given_parameters_fails_loudly_when_rclpy_changes(ros: Ros) -> None:
    """An rclpy without the attribute (or with another type there): an error naming it."""
    ros.init(['test'])
    node = Node('given_parameters_changed', context=ros.context)
    try:
        delattr(node, OVERRIDES_ATTRIBUTE)
        with pytest.raises(RuntimeError, match=r'rclpy 7\.\d+\.\d+: Node\._parameter_overrides '
                                               r'is not a mapping of Parameter \(found NoneType'):
            given_parameters(node)
        setattr(node, OVERRIDES_ATTRIBUTE, {'vehicle.mass_kg': 1500.0})
        with pytest.raises(RuntimeError, match='found dict'):
            given_parameters(node)
    finally:
        node.destroy_node()
