"""The node on standard input types: JointState, Float64 and Int8 on the topics of inputs.*."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header, Int8

from tract_estimator.config.params_file import load_params
from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.ros.parameters import ConfigurationError
from tract_estimator.runtime import (
    Estimator,
    GearSample,
    InputName,
    Status,
    TorqueSample,
    WheelSpeedSample,
)

from .harness import RWD_CONFIG, Probe, Ros, stamp, wait_until
from .test_node import assert_matches

JOINTS = ['wheel_fl', 'wheel_fr', 'wheel_rl', 'wheel_rr']
RPM_PER_RADPS = 60.0 / (2.0 * math.pi)
INPUTS = """    inputs:
      engine_torque:
        topic: /vehicle/engine/torque_actual
        type: std_msgs/msg/Float64
      gear:
        topic: transmission/gear_code
        type: std_msgs/msg/Int8
        values: ['1:1', '2:2', '3:3', '4:4', '78:0', '82:-1']
      wheel_speeds:
        topic: joint_states
        type: sensor_msgs/msg/JointState
        unit: rpm
        joint_names: [wheel_fl, wheel_fr, wheel_rl, wheel_rr]
        signs: [1, -1, 1, -1]
"""


class StandardProbe:
    """Publishes the inputs in standard types where INPUTS puts them."""

    def __init__(self, node: Node) -> None:
        """Create the publishers; the output subscriptions are the harness probe's."""
        self.node = node
        self.torque_pub = node.create_publisher(Float64, '/vehicle/engine/torque_actual',
                                                qos_profile_sensor_data)
        self.gear_pub = node.create_publisher(Int8, 'transmission/gear_code',
                                              qos_profile_sensor_data)
        self.joints_pub = node.create_publisher(JointState, 'joint_states',
                                                qos_profile_sensor_data)

    def connected(self) -> bool:
        """Whether every publisher has matched the node."""
        return all(pub.get_subscription_count() > 0
                   for pub in (self.torque_pub, self.gear_pub, self.joints_pub))

    def publish_joints(self, stamp_ns: int, speeds_radps: tuple[float, ...],
                       names: list[str] | None = None) -> None:
        """A JointState in rpm with the fr and rr joints turning the other way."""
        signs = (1.0, -1.0, 1.0, -1.0)
        velocity = [sign * speed * RPM_PER_RADPS for sign, speed in zip(signs, speeds_radps,
                                                                        strict=True)]
        # Another joint first and the wheels in another order, as robot_state_publisher has them.
        order = [2, 0, 3, 1]
        chosen = names or JOINTS
        self.joints_pub.publish(JointState(
            header=Header(stamp=stamp(stamp_ns), frame_id='chassis'),
            name=['steering', *(chosen[index] for index in order if index < len(chosen))],
            velocity=[0.1, *(velocity[index] for index in order if index < len(chosen))]))


def _config(tmp_path: Path) -> Path:
    path = tmp_path / 'standard.yaml'
    path.write_text(RWD_CONFIG.read_text(encoding='utf-8').rstrip('\n') + '\n' + INPUTS,
                    encoding='utf-8')
    return path


def _start(ros: Ros, config: Path) -> tuple[TractEstimatorNode, StandardProbe, Probe]:
    ros.init(['test', '--ros-args', '--params-file', str(config)])
    node = TractEstimatorNode(context=ros.context)
    outputs = ros.probe()
    standard = StandardProbe(outputs.node)
    ros.spin(node, outputs.node)
    assert wait_until(lambda: standard.connected() and all(
        sub.get_publisher_count() > 0 for sub in outputs.subscriptions[:3]))
    return node, standard, outputs


def _send_torque_gear(node: TractEstimatorNode, standard: StandardProbe, torque_nm: float,
                      code: int) -> None:
    stats = node.estimator.stats
    before = (stats[InputName.ENGINE_TORQUE].received, stats[InputName.GEAR].received)
    standard.torque_pub.publish(Float64(data=torque_nm))
    standard.gear_pub.publish(Int8(data=code))
    assert wait_until(lambda: (stats[InputName.ENGINE_TORQUE].received > before[0]
                               and stats[InputName.GEAR].received > before[1]))


def test_standard_types_give_the_estimators_outputs(ros: Ros, tmp_path: Path) -> None:
    """Float64 torque, an Int8 gear code and a JointState in rpm: the native inputs' outputs."""
    node, standard, outputs = _start(ros, _config(tmp_path))
    radius = load_params(RWD_CONFIG).vehicle.tire_radius_m
    speeds = (8.0 / radius, 8.0 / radius, 8.4 / radius, 8.2 / radius)
    _send_torque_gear(node, standard, 180.0, 2)
    now_ns = node.get_clock().now().nanoseconds
    standard.publish_joints(now_ns, speeds)
    received = outputs.wait_outputs(now_ns)
    expected = Estimator(load_params(RWD_CONFIG))
    expected.on_engine_torque(TorqueSample(now_ns, 180.0))
    expected.on_gear(GearSample(now_ns, 2))
    output = expected.on_wheel_speeds(WheelSpeedSample(now_ns, speeds))
    assert output.status is Status.OK
    assert_matches(received, output)
    assert received[0].header.frame_id == 'chassis'
    assert node.estimator.stats[InputName.WHEEL_SPEEDS].rejected == 0


def test_a_code_not_in_the_table_and_a_missing_joint_are_invalid(ros: Ros,
                                                                 tmp_path: Path) -> None:
    """Gear code 80 (P, not in the table) and a JointState without a wheel: INVALID, counted."""
    node, standard, outputs = _start(ros, _config(tmp_path))
    speeds = (25.0, 25.0, 25.0, 25.0)
    _send_torque_gear(node, standard, 100.0, 1)
    _send_torque_gear(node, standard, 100.0, ord('P'))
    first = node.get_clock().now().nanoseconds
    standard.publish_joints(first, speeds)
    _, state, _ = outputs.wait_outputs(first)
    assert state.status == Status.INVALID
    stats = node.estimator.stats
    assert stats[InputName.GEAR].rejected == 1
    assert stats[InputName.GEAR].last_rejection == (
        'gear code 80 is not in inputs.gear.values (codes 1, 2, 3, 4, 78, 82)')
    _send_torque_gear(node, standard, 100.0, 1)
    second = first + 10_000_000
    standard.publish_joints(second, speeds, names=JOINTS[:3])
    _, state, _ = outputs.wait_outputs(second)
    assert state.status == Status.INVALID
    assert stats[InputName.WHEEL_SPEEDS].rejected == 1
    assert "joint 'wheel_rr' (rear_right" in stats[InputName.WHEEL_SPEEDS].last_rejection
    third = second + 10_000_000
    standard.publish_joints(third, speeds)
    _, state, _ = outputs.wait_outputs(third)
    assert state.status == Status.OK


def test_units_may_change_while_running_but_topics_may_not(ros: Ros, tmp_path: Path) -> None:
    """Unit and tire radius update the conversion; topic and type are read-only."""
    node, _, _ = _start(ros, _config(tmp_path))
    result = node.set_parameters([Parameter('inputs.wheel_speeds.unit', value='km/h')])[0]
    assert result.successful, result.reason
    result = node.set_parameters([Parameter('vehicle.tire_radius_m', value=0.35)])[0]
    assert result.successful, result.reason
    adapter = node.inputs.adapters.wheel_speeds
    assert (adapter.unit.value, adapter.tire_radius_m) == ('km/h', 0.35)
    for name, value in (('inputs.wheel_speeds.topic', 'other'),
                        ('inputs.gear.type', 'std_msgs/msg/UInt8')):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and 'read-only' in result.reason
    refused = node.set_parameters([Parameter('inputs.gear.values', value=['1:9000'])])[0]
    assert not refused.successful
    assert "inputs.gear.values[0] = '1:9000': gear index 9000 must be in -1..127" in (
        refused.reason)


@pytest.mark.parametrize(('extra', 'problem'), [
    ('    inputs:\n      wheel_speeds:\n        type: sensor_msgs/msg/Imu\n',
     "inputs.wheel_speeds.type = 'sensor_msgs/msg/Imu': must be one of "
     'tract_estimator_msgs/msg/WheelSpeeds | sensor_msgs/msg/JointState'),
    ('    inputs:\n      gear:\n        values: [\'1:1\']\n',
     "inputs.gear.values = ['1:1']: a table needs a std_msgs code"),
])
def test_bad_inputs_stop_the_node_at_start(ros: Ros, tmp_path: Path, extra: str,
                                           problem: str) -> None:
    """An unknown type or a table for GearState: ConfigurationError naming the parameter."""
    path = tmp_path / 'bad.yaml'
    path.write_text(RWD_CONFIG.read_text(encoding='utf-8').rstrip('\n') + '\n' + extra,
                    encoding='utf-8')
    ros.init(['test', '--ros-args', '--params-file', str(path)])
    with pytest.raises(ConfigurationError) as caught:
        TractEstimatorNode(context=ros.context)
    assert any(line.startswith(problem) for line in caught.value.problems), caught.value
