"""The node over real rclpy pub/sub in one process: outputs, status, parameters, names."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import rclpy
from rclpy.parameter import Parameter
from tract_estimator_msgs.msg import TorqueCap, TractionState, WheelLoads

import tract_estimator.ros.node as node_module
from tract_estimator.config.params_file import load_params
from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.runtime import (
    Estimator,
    EstimatorOutput,
    GearSample,
    InputName,
    Status,
    TorqueSample,
    WheelSpeedSample,
)

from .harness import RWD_CONFIG, Probe, Ros, assert_close, wait_until

SPEED_MPS = 8.0
T0_NS = 1_000_000_000_000


def _speeds(radius_m: float, rear_slip: float = 0.0,
            speed_mps: float = SPEED_MPS) -> tuple[float, float, float, float]:
    front = speed_mps / radius_m
    return (front, front, front * (1.0 + rear_slip), front * (1.0 + rear_slip))


def _start(ros: Ros, config: Path = RWD_CONFIG, *extra: str) -> tuple[TractEstimatorNode, Probe]:
    ros.init(['test', '--ros-args', '--params-file', str(config), *extra])
    node = TractEstimatorNode(context=ros.context)
    probe = ros.probe()
    ros.spin(node, probe.node)
    assert wait_until(probe.connected), 'probe did not match the node'
    return node, probe


def _publish_torque_gear(node: TractEstimatorNode, probe: Probe, stamp_ns: int,
                        torque_nm: float, gear: int) -> None:
    """Publish torque and gear and wait until the node has taken both."""
    stats = node.estimator.stats
    before = (stats[InputName.ENGINE_TORQUE].received, stats[InputName.GEAR].received)
    probe.publish_inputs(stamp_ns=stamp_ns, torque_nm=torque_nm, gear=gear)
    assert wait_until(lambda: (stats[InputName.ENGINE_TORQUE].received > before[0]
                               and stats[InputName.GEAR].received > before[1]))


def assert_matches(outputs: tuple[WheelLoads, TractionState, TorqueCap],
                   expected: EstimatorOutput) -> None:
    """The three messages carry exactly the estimator's output (1e-6)."""
    loads, state, cap = outputs
    estimate = expected.estimate
    for actual, wanted in ((loads.front_left, estimate.loads.front_left_n),
                           (loads.front_right, estimate.loads.front_right_n),
                           (loads.rear_left, estimate.loads.rear_left_n),
                           (loads.rear_right, estimate.loads.rear_right_n),
                           (state.drive_force_n, estimate.drive_force_n),
                           (state.traction_limit_n, estimate.limit.force_n),
                           (state.margin, estimate.margin),
                           (state.speed_mps, estimate.speed_mps),
                           (state.accel_mps2, estimate.accel_mps2),
                           (state.friction_coefficient, expected.record.friction_coefficient),
                           (cap.max_torque_nm, expected.record.torque_cap_nm)):
        assert_close(actual, wanted)
    for actual, wanted in zip(state.slip_ratio, estimate.slip_ratio, strict=True):
        assert_close(float(actual), wanted)
    assert state.status == expected.status
    assert cap.active == expected.record.cap_active


def test_rwd_outputs_equal_the_estimator(ros: Ros) -> None:
    """The book's rear-drive car: loads, limit, margin, cap and slip equal the core's (1e-6)."""
    params = load_params(RWD_CONFIG)
    node, probe = _start(ros)
    reference = Estimator(params)
    radius = params.vehicle.tire_radius_m
    for index, (torque, gear, slip) in enumerate(((150.0, 1, 0.0), (300.0, 2, 0.05),
                                                  (-80.0, -1, 0.0), (200.0, 0, 0.0))):
        stamp_ns = T0_NS + index * 10_000_000
        speeds = _speeds(radius, slip, -SPEED_MPS if gear == -1 else SPEED_MPS)
        _publish_torque_gear(node, probe, stamp_ns, torque, gear)
        probe.publish_inputs(stamp_ns=stamp_ns, speeds_radps=speeds)
        reference.on_engine_torque(TorqueSample(stamp_ns, torque))
        reference.on_gear(GearSample(stamp_ns, gear))
        expected = reference.on_wheel_speeds(WheelSpeedSample(stamp_ns, speeds))
        outputs = probe.wait_outputs(stamp_ns)
        assert expected.status is Status.OK
        assert_matches(outputs, expected)
        assert all(msg.header.frame_id == 'base_link' for msg in outputs)
    _loads, neutral_state, neutral_cap = outputs
    assert neutral_state.drive_force_n == 0.0
    assert neutral_cap.max_torque_nm == math.inf


def test_stale_before_inputs_and_after_a_timeout(ros: Ros) -> None:
    """STALE with the fallback cap before torque and gear arrive and once they time out."""
    node, probe = _start(ros)
    radius = load_params(RWD_CONFIG).vehicle.tire_radius_m
    probe.publish_inputs(stamp_ns=T0_NS, speeds_radps=_speeds(radius))
    _loads, state, cap = probe.wait_outputs(T0_NS)
    assert state.status == TractionState.STATUS_STALE
    assert cap.max_torque_nm == node.estimator.settings.fallback_torque_cap_nm
    _publish_torque_gear(node, probe, T0_NS + 10_000_000, 100.0, 1)
    probe.publish_inputs(stamp_ns=T0_NS + 20_000_000, speeds_radps=_speeds(radius))
    _loads, state, cap = probe.wait_outputs(T0_NS + 20_000_000)
    assert state.status == TractionState.STATUS_OK
    assert cap.max_torque_nm > 0.0
    late_ns = T0_NS + 10_000_000 + 600_000_000  # torque timeout is 0.5 s by stamps
    probe.publish_inputs(stamp_ns=late_ns, speeds_radps=_speeds(radius))
    _loads, state, cap = probe.wait_outputs(late_ns)
    assert state.status == TractionState.STATUS_STALE
    assert cap.max_torque_nm == 0.0


@pytest.mark.parametrize(('torque_nm', 'gear', 'speed_nan'), [
    (math.nan, 1, False), (100.0, 9, False), (100.0, 1, True), (1.0e6, 1, False)])
def test_invalid_inputs_then_recovery(ros: Ros, torque_nm: float, gear: int,
                                      speed_nan: bool) -> None:
    """A NaN, out-of-range value or unknown gear gives INVALID, and the node answers after."""
    node, probe = _start(ros)
    radius = load_params(RWD_CONFIG).vehicle.tire_radius_m
    _publish_torque_gear(node, probe, T0_NS, 120.0, 1)
    probe.publish_inputs(stamp_ns=T0_NS, speeds_radps=_speeds(radius))
    assert probe.wait_outputs(T0_NS)[1].status == TractionState.STATUS_OK
    bad_ns = T0_NS + 10_000_000
    _publish_torque_gear(node, probe, bad_ns, torque_nm, gear)
    speeds = (math.nan, *_speeds(radius)[1:]) if speed_nan else _speeds(radius)
    probe.publish_inputs(stamp_ns=bad_ns, speeds_radps=speeds)
    _loads, state, _cap = probe.wait_outputs(bad_ns)
    assert state.status == TractionState.STATUS_INVALID
    assert math.isfinite(state.traction_limit_n)
    assert sum(stats.rejected for stats in node.estimator.stats.values()) == 1
    good_ns = T0_NS + 20_000_000
    _publish_torque_gear(node, probe, good_ns, 120.0, 1)
    probe.publish_inputs(stamp_ns=good_ns, speeds_radps=_speeds(radius))
    assert probe.wait_outputs(good_ns)[1].status == TractionState.STATUS_OK


def test_friction_update_rejected_out_of_range_and_applied_in_range(ros: Ros) -> None:
    """Friction 3.0 is refused with a reason, changing nothing; 0.3 scales the limit live."""
    params = load_params(RWD_CONFIG)
    node, probe = _start(ros)
    radius = params.vehicle.tire_radius_m
    _publish_torque_gear(node, probe, T0_NS, 150.0, 1)
    probe.publish_inputs(stamp_ns=T0_NS, speeds_radps=_speeds(radius))
    before = probe.wait_outputs(T0_NS)[1]

    [refused] = node.set_parameters([Parameter('road.friction_coefficient', value=3.0)])
    assert not refused.successful
    assert 'road.friction_coefficient' in refused.reason or '3.0' in refused.reason
    [refused_jointly] = node.set_parameters(
        [Parameter('vehicle.cg_to_front_axle_m', value=5.0)])
    assert not refused_jointly.successful
    assert 'cg_to_front_axle_m' in refused_jointly.reason
    assert node.get_parameter('road.friction_coefficient').value == pytest.approx(0.62)
    probe.publish_inputs(stamp_ns=T0_NS + 1, speeds_radps=_speeds(radius))
    assert_close(probe.wait_outputs(T0_NS + 1)[1].traction_limit_n, before.traction_limit_n)

    [accepted] = node.set_parameters([Parameter('road.friction_coefficient', value=0.3)])
    assert accepted.successful
    probe.publish_inputs(stamp_ns=T0_NS + 2, speeds_radps=_speeds(radius))
    after = probe.wait_outputs(T0_NS + 2)
    reference = Estimator(params.with_friction(0.3))
    reference.on_engine_torque(TorqueSample(T0_NS, 150.0))
    reference.on_gear(GearSample(T0_NS, 1))
    assert_matches(after, reference.on_wheel_speeds(WheelSpeedSample(T0_NS + 2,
                                                                     _speeds(radius))))
    assert after[1].friction_coefficient == pytest.approx(0.3)
    assert after[1].traction_limit_n < 0.5 * before.traction_limit_n


def test_parameter_service_rejects_with_reason(ros: Ros) -> None:
    """Through the SetParameters service (what `ros2 param set` uses) a bad value is refused."""
    from rcl_interfaces.srv import SetParameters

    node, probe = _start(ros)
    client = probe.node.create_client(SetParameters, '/tract_estimator/set_parameters')
    assert client.wait_for_service(timeout_sec=5.0)
    for value, ok in ((-1.0, False), (0.7, True)):
        request = SetParameters.Request(parameters=[
            Parameter('estimator.gear_timeout_s', value=value).to_parameter_msg()])
        future = client.call_async(request)
        assert wait_until(future.done)
        [result] = future.result().results
        assert result.successful is ok
        if not ok:
            assert 'estimator.gear_timeout_s' in result.reason
    assert node.estimator.settings.gear_timeout_s == pytest.approx(0.7)


def test_fewer_gears_drop_the_engaged_one_and_the_node_recovers(ros: Ros) -> None:
    """Fewer gears than the engaged one: STALE until a valid gear, never an error."""
    node, probe = _start(ros)
    radius = load_params(RWD_CONFIG).vehicle.tire_radius_m
    _publish_torque_gear(node, probe, T0_NS, 100.0, 5)
    result = node.set_parameters_atomically([
        Parameter('drivetrain.gear_ratios', value=[3.5, 2.14]),
        Parameter('drivetrain.gear_efficiencies', value=[0.95, 0.95])])
    assert result.successful
    probe.publish_inputs(stamp_ns=T0_NS + 1, speeds_radps=_speeds(radius))
    assert probe.wait_outputs(T0_NS + 1)[1].status == TractionState.STATUS_STALE
    assert node._diagnostics.callback_errors == 0
    _publish_torque_gear(node, probe, T0_NS + 2, 100.0, 2)
    probe.publish_inputs(stamp_ns=T0_NS + 3, speeds_radps=_speeds(radius))
    assert probe.wait_outputs(T0_NS + 3)[1].status == TractionState.STATUS_OK


@pytest.mark.parametrize('section', ['/**', '/car1/tract_estimator'])
def test_namespace_remap_and_params_file_forms(ros: Ros, tmp_path: Path, section: str) -> None:
    """Under /car1 with wheel_speeds remapped, both YAML forms set the node's parameters."""
    text = RWD_CONFIG.read_text(encoding='utf-8').replace('/**:', f'{section}:').replace(
        'friction_coefficient: 0.62', 'friction_coefficient: 0.45')
    config = tmp_path / 'car1.yaml'
    config.write_text(text, encoding='utf-8')
    ros.init(['test', '--ros-args', '-r', '__ns:=/car1', '-r', 'wheel_speeds:=ws_in',
              '--params-file', str(config)])
    node = TractEstimatorNode(context=ros.context)
    assert node.get_fully_qualified_name() == '/car1/tract_estimator'
    assert node.get_parameter('road.friction_coefficient').value == pytest.approx(0.45)
    probe = ros.probe(namespace='/car1', speeds_topic='ws_in')
    ros.spin(node, probe.node)
    assert wait_until(probe.connected)
    topics = dict(node.get_topic_names_and_types())
    assert {'/car1/ws_in', '/car1/wheel_loads', '/car1/traction_state', '/car1/torque_cap',
            '/diagnostics'} <= set(topics)
    probe.publish_inputs(stamp_ns=T0_NS, speeds_radps=_speeds(0.3302))
    assert probe.wait_outputs(T0_NS)[1].friction_coefficient == pytest.approx(0.45)


def test_the_wait_set_holds_no_more_than_the_node_needs(
        ros: Ros, monkeypatch: pytest.MonkeyPatch) -> None:
    """No QoS-event waitable, also with sim time; the name-check timer goes after its checks."""
    monkeypatch.setattr(node_module, 'NAME_CHECKS', 2)
    monkeypatch.setattr(node_module, 'NAME_CHECK_PERIOD_S', 0.05)
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG)])
    bare = rclpy.create_node('bare', context=ros.context)
    base = len(list(bare.waitables))
    bare.create_publisher(TorqueCap, 'extra', 1)
    assert len(list(bare.waitables)) > base > 0  # rclpy's default event handlers
    node = TractEstimatorNode(context=ros.context)
    assert len(list(node.publishers)) == 6  # four outputs, /diagnostics, /parameter_events
    assert len(list(node.subscriptions)) == 3
    assert list(node.waitables) == []
    node.set_parameters([Parameter('use_sim_time', value=True)])  # rclpy subscribes /clock
    assert len(list(node.subscriptions)) == 4
    assert list(node.waitables) == []
    node.set_parameters([Parameter('use_sim_time', value=False)])
    assert len(list(node.timers)) == 2  # the diagnostics report and the name check
    ros.spin(node)
    assert wait_until(lambda: len(list(node.timers)) == 1, 5.0)
    assert [timer.timer_period_ns for timer in node.timers] == [1_000_000_000]
