"""/diagnostics of the node, on wall time and on sim time (/clock)."""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from tract_estimator_msgs.msg import TractionState

from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.runtime import InputName

from .harness import RWD_CONFIG, Probe, Ros, stamp, wait_until

T0_NS = 2_000_000_000_000
SPEEDS = (20.0, 20.0, 20.0, 20.0)


def _status(array: DiagnosticArray) -> DiagnosticStatus:
    [status] = array.status
    return status


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {item.key: item.value for item in status.values}


def _next_report(probe: Probe, timeout_s: float = 3.0) -> DiagnosticStatus:
    count = len(probe.diagnostics)
    assert wait_until(lambda: len(probe.diagnostics) > count, timeout_s), 'no diagnostics'
    return _status(probe.diagnostics[-1])


def _start(ros: Ros, *extra: str) -> tuple[TractEstimatorNode, Probe]:
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG), *extra])
    node = TractEstimatorNode(context=ros.context)
    probe = ros.probe()
    ros.spin(node, probe.node)
    assert wait_until(probe.connected)
    return node, probe


def test_levels_stale_ok_warn(ros: Ros) -> None:
    """STALE before inputs; OK with rates and counts; WARN after a rejection or margin < 0."""
    node, probe = _start(ros, '-p', 'diagnostics.period_s:=0.2')
    first = _next_report(probe)
    assert first.level == DiagnosticStatus.STALE
    assert first.name == '/tract_estimator: traction'
    assert first.hardware_id == '/tract_estimator'
    assert _values(first)['wheel_speeds age [s]'] == 'never'

    probe.publish_inputs(stamp_ns=T0_NS, torque_nm=50.0, gear=3)
    assert wait_until(lambda: node.estimator.stats[InputName.GEAR].received == 1)
    for index in range(40):
        probe.publish_inputs(stamp_ns=T0_NS + index * 10_000_000, speeds_radps=SPEEDS)
        time.sleep(0.01)
    assert wait_until(lambda: len(probe.traction_state) == 40)
    probe.diagnostics.clear()
    report = _next_report(probe)
    values = _values(report)
    assert report.level == DiagnosticStatus.OK, report.message
    assert values['wheel_speeds received'] == '40'
    assert values['outputs published'] == '40'
    assert values['callback errors'] == '0'
    assert float(values['minimum margin']) > 0.0
    assert float(values['engine_torque age [s]']) > 0.0
    assert values['friction source'] == 'PRIOR'  # gripping: the estimate rests on the prior
    assert float(values['friction coefficient']) == node.estimator.params.road.friction_coefficient
    assert float(values['friction std']) > 0.0
    assert set(values) >= {f'{name} {key}' for name in ('engine_torque', 'gear', 'wheel_speeds')
                           for key in ('rate [Hz]', 'age [s]', 'received', 'rejected',
                                       'last rejection')}

    probe.publish_inputs(stamp_ns=T0_NS + 500_000_000, gear=7, speeds_radps=SPEEDS)
    assert wait_until(lambda: node.estimator.stats[InputName.GEAR].rejected == 1)
    warned = _next_report(probe)
    assert warned.level == DiagnosticStatus.WARN
    assert 'gear' in warned.message
    assert _values(warned)['gear last rejection'].startswith('gear = 7')

    probe.publish_inputs(stamp_ns=T0_NS + 600_000_000, torque_nm=900.0, gear=1,
                         speeds_radps=SPEEDS)
    assert wait_until(lambda: any(msg.margin < 0.0 for msg in probe.traction_state))
    probe.diagnostics.clear()
    beyond = _next_report(probe)
    assert beyond.level == DiagnosticStatus.WARN
    assert float(_values(beyond)['minimum margin']) < 0.0


def test_sim_time_drives_timer_and_zero_stamps(ros: Ros) -> None:
    """With use_sim_time the report follows /clock, and zero stamps take the sim time."""
    node, probe = _start(ros, '-p', 'use_sim_time:=true')
    clock_pub = probe.node.create_publisher(Clock, '/clock', 10)
    assert wait_until(lambda: clock_pub.get_subscription_count() > 0)
    time.sleep(1.3)  # more than the 1 s period of wall time: no report while /clock is silent
    assert probe.diagnostics == []

    sim_ns = 100_500_000_000
    clock_pub.publish(Clock(clock=stamp(sim_ns)))
    assert wait_until(lambda: node.get_clock().now().nanoseconds == sim_ns)
    report_array = None
    assert wait_until(lambda: len(probe.diagnostics) > 0)
    report_array = probe.diagnostics[-1]
    assert report_array.header.stamp.sec == 100

    probe.publish_inputs(stamp_ns=0, torque_nm=50.0, gear=2)
    assert wait_until(lambda: node.estimator.stats[InputName.GEAR].received == 1)
    probe.publish_inputs(stamp_ns=0, speeds_radps=SPEEDS)
    _loads, state, _cap = probe.wait_outputs(sim_ns)
    assert state.status == TractionState.STATUS_OK

    count = len(probe.diagnostics)
    time.sleep(1.2)  # sim time frozen: no new report however long we wait
    assert len(probe.diagnostics) == count
    clock_pub.publish(Clock(clock=stamp(sim_ns + 1_100_000_000)))
    assert wait_until(lambda: len(probe.diagnostics) > count)
    assert math.isclose(float(_values(_status(probe.diagnostics[-1]))['wheel_speeds age [s]']),
                        1.1, abs_tol=1e-6)


def test_use_sim_time_switched_live_moves_the_receipt_clock(ros: Ros) -> None:
    """use_sim_time set on a running node: zero stamps take /clock's time, then wall time again."""
    # No report in the test (where the node re-reads the clock's mode too): the update does it.
    node, probe = _start(ros, '-p', 'diagnostics.period_s:=3600.0')
    probe.publish_inputs(stamp_ns=0, torque_nm=50.0, gear=2)
    assert wait_until(lambda: node.estimator.stats[InputName.GEAR].received == 1)
    before_ns = time.time_ns()
    probe.publish_inputs(stamp_ns=0, speeds_radps=SPEEDS)
    assert wait_until(lambda: len(probe.traction_state) == 1)
    wall_ns = probe.traction_state[-1].header.stamp.sec * 1_000_000_000 + (
        probe.traction_state[-1].header.stamp.nanosec)
    assert before_ns <= wall_ns <= time.time_ns()

    [result] = node.set_parameters([Parameter('use_sim_time', value=True)])
    assert result.successful
    clock_pub = probe.node.create_publisher(Clock, '/clock', 10)
    assert wait_until(lambda: clock_pub.get_subscription_count() > 0)
    sim_ns = wall_ns + 100_000_000_000  # ahead: no clock jump back
    clock_pub.publish(Clock(clock=stamp(sim_ns)))
    assert wait_until(lambda: node.get_clock().now().nanoseconds == sim_ns)
    probe.publish_inputs(stamp_ns=0, torque_nm=50.0, gear=2)
    probe.publish_inputs(stamp_ns=0, speeds_radps=SPEEDS)
    probe.wait_outputs(sim_ns)

    [result] = node.set_parameters([Parameter('use_sim_time', value=False)])
    assert result.successful
    count = len(probe.traction_state)
    probe.publish_inputs(stamp_ns=0, speeds_radps=SPEEDS)
    assert wait_until(lambda: len(probe.traction_state) > count)
    last = probe.traction_state[-1].header.stamp
    assert abs(last.sec * 1_000_000_000 + last.nanosec - time.time_ns()) < 5_000_000_000


def test_period_update_restarts_the_timer(ros: Ros) -> None:
    """Setting diagnostics.period_s live to 0.1 s gives about ten reports a second."""
    node, probe = _start(ros)
    [result] = node.set_parameters([Parameter('diagnostics.period_s', value=0.1)])
    assert result.successful
    probe.diagnostics.clear()
    time.sleep(1.0)
    assert 5 <= len(probe.diagnostics) <= 12
    [refused] = node.set_parameters([Parameter('diagnostics.period_s', value=0.0)])
    assert not refused.successful
