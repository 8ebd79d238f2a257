"""The inputs.* parameters: topics, types, units, joints, signs and the gear table."""

from __future__ import annotations

from pathlib import Path

import pytest

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.inputs import (
    INPUT_PARAMETERS,
    InputsConfig,
    inputs_from_flat,
    load_inputs,
    topic_name_problem,
)
from tract_estimator.config.parameter_schema import ParameterKind
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.units import SpeedUnit, TorqueUnit
from tract_estimator.runtime import InputName
from tract_estimator.runtime.adapters import (
    INPUT_TYPES,
    GearAdapter,
    InputAdapters,
    InputType,
    TorqueAdapter,
    WheelSpeedAdapter,
)

REPO = Path(__file__).resolve().parents[2]
DEFAULT_TEXT = (REPO / 'config' / 'default.yaml').read_text(encoding='utf-8')

STANDARD_INPUTS = """    inputs:
      engine_torque:
        topic: /vehicle/engine/torque_actual
        type: std_msgs/msg/Float32
        unit: '%'
        reference_torque_nm: 350.0
      gear:
        type: std_msgs/UInt8
        values: ['1:1', '2:2', '0x4E:0', '82:-1']
      wheel_speeds:
        topic: joint_states
        type: sensor_msgs/msg/JointState
        unit: km/h
        joint_names: [wheel_fl, wheel_fr, wheel_rl, wheel_rr]
        signs: [1, -1, 1, -1]
"""


def _problems(flat: dict[str, object]) -> list[str]:
    with pytest.raises(ParameterError) as caught:
        inputs_from_flat(flat)
    return caught.value.problems


def test_defaults_are_the_estimators_own_topics_and_types() -> None:
    """No inputs.* keys: the relative names and tract_estimator_msgs, nothing converted."""
    inputs = inputs_from_flat({})
    assert inputs == InputsConfig()
    assert inputs.native
    assert dict(inputs.topics) == {name: name.value for name in InputName}
    assert [inputs.type_of(name) for name in InputName] == [
        types[0] for types in INPUT_TYPES.values()]


def test_every_parameter_has_a_description_and_sensible_kind() -> None:
    """Topics and types are read-only strings; the choices are the adapters' types and units."""
    specs = {spec.name: spec for spec in INPUT_PARAMETERS}
    for name in InputName:
        assert specs[f'inputs.{name}.topic'].read_only
        assert specs[f'inputs.{name}.type'].choices == tuple(INPUT_TYPES[name])
    assert specs['inputs.wheel_speeds.unit'].choices == tuple(SpeedUnit)
    assert specs['inputs.engine_torque.unit'].choices == tuple(TorqueUnit)
    assert specs['inputs.gear.values'].kind is ParameterKind.STRING_ARRAY
    assert specs['inputs.wheel_speeds.signs'].kind is ParameterKind.INTEGER_ARRAY
    assert all(spec.description and not spec.required for spec in INPUT_PARAMETERS)


def test_a_parameter_file_with_standard_inputs(tmp_path: Path) -> None:
    """The file's inputs.* give the topics and adapters; short type names are accepted."""
    path = tmp_path / 'car.yaml'
    path.write_text(DEFAULT_TEXT.rstrip('\n') + '\n' + STANDARD_INPUTS, encoding='utf-8')
    inputs = load_inputs(path)
    assert dict(inputs.topics) == {InputName.ENGINE_TORQUE: '/vehicle/engine/torque_actual',
                                   InputName.GEAR: 'gear',
                                   InputName.WHEEL_SPEEDS: 'joint_states'}
    assert not inputs.native
    assert inputs.adapters == InputAdapters(
        engine_torque=TorqueAdapter(type=InputType.FLOAT32, unit=TorqueUnit.PERCENT,
                                    reference_torque_nm=350.0),
        gear=GearAdapter(type=InputType.UINT8, table={1: 1, 2: 2, 78: 0, 82: -1}),
        wheel_speeds=WheelSpeedAdapter(
            type=InputType.JOINT_STATE, unit=SpeedUnit.KILOMETRES_PER_HOUR,
            tire_radius_m=0.32, joint_names=('wheel_fl', 'wheel_fr', 'wheel_rl', 'wheel_rr'),
            signs=(1, -1, 1, -1)))


@pytest.mark.parametrize(('flat', 'problem'), [
    ({'inputs.wheel_speeds.type': 'sensor_msgs/msg/Imu'},
     "inputs.wheel_speeds.type = 'sensor_msgs/msg/Imu': must be one of "
     'tract_estimator_msgs/msg/WheelSpeeds | sensor_msgs/msg/JointState'),
    ({'inputs.gear.type': 'std_msgs/msg/Float64'},
     "inputs.gear.type = 'std_msgs/msg/Float64': must be one of "
     'tract_estimator_msgs/msg/GearState | std_msgs/msg/Int8 | std_msgs/msg/Int32 | '
     'std_msgs/msg/UInt8'),
    ({'inputs.wheel_speeds.unit': 'kph'},
     "inputs.wheel_speeds.unit = 'kph': must be one of rad/s | rpm | km/h | m/s | mph"),
    ({'inputs.wheel_speeds.unit': 'rpm'},
     "inputs.wheel_speeds.unit = 'rpm': applies to sensor_msgs/msg/JointState; "
     'tract_estimator_msgs/msg/WheelSpeeds is in rad/s'),
    ({'inputs.wheel_speeds.type': 'sensor_msgs/msg/JointState',
      'inputs.wheel_speeds.unit': 'm/s'},
     "inputs.wheel_speeds.unit = 'm/s': a rim speed needs vehicle.tire_radius_m > 0 "
     '(got None)'),
    ({'inputs.wheel_speeds.signs': [1, 1, 1, -1]},
     'inputs.wheel_speeds.signs = [1, 1, 1, -1]: apply to sensor_msgs/msg/JointState; '
     'tract_estimator_msgs/msg/WheelSpeeds is positive rolling forward'),
    ({'inputs.wheel_speeds.signs': [1, 1, 2, 1]},
     'inputs.wheel_speeds.signs = [1, 1, 2, 1]: must be four integers, each 1 or -1 '
     '(front_left, front_right, rear_left, rear_right)'),
    ({'inputs.wheel_speeds.signs': [1.0, 1.0, 1.0, 1.0]},
     'inputs.wheel_speeds.signs = [1.0, 1.0, 1.0, 1.0]: must be a non-empty list of integers '
     '(no decimal point)'),
    ({'inputs.wheel_speeds.joint_names': ['a', 'b', 'a', 'c']},
     "inputs.wheel_speeds.joint_names = ['a', 'b', 'a', 'c']: must be four different joint "
     'names (front_left, front_right, rear_left, rear_right)'),
    ({'inputs.engine_torque.unit': '%'},
     "inputs.engine_torque.unit = '%': applies to a std_msgs torque; "
     'tract_estimator_msgs/msg/EngineTorque is in N*m'),
    ({'inputs.engine_torque.type': 'std_msgs/msg/Float64', 'inputs.engine_torque.unit': '%'},
     "inputs.engine_torque.reference_torque_nm = 0.0: unit '%' needs the torque that 100 % "
     'stands for, in (0, 100000] N m'),
    ({'inputs.engine_torque.reference_torque_nm': 300},
     'inputs.engine_torque.reference_torque_nm = 300: must be a floating-point number '
     '(write 300.0: ROS parameters are typed)'),
    ({'inputs.gear.values': ['1:1']},
     "inputs.gear.values = ['1:1']: a table needs a std_msgs code (inputs.gear.type: "
     'std_msgs/msg/Int8 | std_msgs/msg/Int32 | std_msgs/msg/UInt8); '
     'tract_estimator_msgs/msg/GearState carries the gear index'),
    ({'inputs.gear.type': 'std_msgs/msg/Int8', 'inputs.gear.values': ['1:1', 61]},
     "inputs.gear.values = ['1:1', 61]: must be a non-empty list of strings (quote each "
     "item, e.g. ['1:1', '78:0'])"),
    ({'inputs.gear.type': 'std_msgs/msg/Int8', 'inputs.gear.values': ['1=1']},
     "inputs.gear.values[0] = '1=1': must be 'code:index' with whole numbers, e.g. '78:0' "
     "(or the one entry 'identity')"),
    ({'inputs.gear.type': 'std_msgs/msg/Int8', 'inputs.gear.values': ['200:1']},
     "inputs.gear.values[0] = '200:1': code 200 does not fit std_msgs/msg/Int8 (-128..127)"),
    ({'inputs.gear.type': 'std_msgs/msg/Int8', 'inputs.gear.values': ['1:-2']},
     "inputs.gear.values[0] = '1:-2': gear index -2 must be in -1..127 (-1 reverse, "
     '0 neutral, 1.. forward)'),
    ({'inputs.gear.type': 'std_msgs/msg/Int8', 'inputs.gear.values': ['1:1', '1:2']},
     "inputs.gear.values[1] = '1:2': code 1 is listed twice"),
    ({'inputs.gear.values.78': 0},
     "inputs.gear.values.78: inputs.gear.values is a list of 'code:index' strings, not a map "
     "(ROS parameters have none): write ['1:1', '78:0']"),
    ({'inputs.gear.topic': '~/gear'},
     "inputs.gear.topic = '~/gear': not a ROS topic name: tokens of letters, digits and _ (not "
     'starting with a digit) joined by /, relative like wheel_speeds or absolute like '
     '/car/wheel_speeds'),
    ({'inputs.gear.topic': 'engine_torque'},
     "inputs.gear.topic = 'engine_torque': the topic of inputs.engine_torque.topic too; each "
     'input needs its own'),
])
def test_bad_values_are_one_line_each(flat: dict[str, object], problem: str) -> None:
    """Each bad value is one line naming the parameter, its value and what is allowed."""
    assert _problems(flat) == [problem]


def test_unknown_keys_list_the_known_ones() -> None:
    """A typo under inputs is an error listing every inputs parameter."""
    (problem,) = _problems({'inputs.wheel_speeds.joints': ['a', 'b', 'c', 'd']})
    assert problem.startswith('inputs.wheel_speeds.joints: unknown parameter; inputs has: '
                              'engine_torque.topic, engine_torque.type, gear.topic')


def test_every_problem_is_reported_at_once(tmp_path: Path) -> None:
    """Several bad values in a file: one ParameterFileError naming the file, a line each."""
    path = tmp_path / 'car.yaml'
    path.write_text(DEFAULT_TEXT.rstrip('\n') + '\n    inputs:\n      gear:\n        type: Int8\n'
                    '      wheel_speeds:\n        signs: [1, 1]\n', encoding='utf-8')
    with pytest.raises(ParameterFileError) as caught:
        load_inputs(path)
    assert caught.value.source == str(path)
    assert [line.split(':', 1)[0] for line in caught.value.problems] == [
        "inputs.gear.type = 'Int8'", 'inputs.wheel_speeds.signs = [1, 1]']


@pytest.mark.parametrize(('topic', 'valid'), [
    ('wheel_speeds', True), ('/wheel_speeds', True), ('car1/wheel_speeds', True),
    ('/vehicle/engine/torque_actual', True), ('_hidden', True),
    ('', False), ('/', False), ('wheel speeds', False), ('a//b', False), ('a/', False),
    ('1abc', False), ('a/2b', False), ('~/x', False), ('{node}/x', False),
])
def test_topic_names(topic: str, valid: bool) -> None:
    """Relative and absolute ROS names are topics; private, empty and malformed ones are not."""
    assert (topic_name_problem(topic) is None) is valid
