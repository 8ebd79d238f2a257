"""The node's topic watch: endpoints of other nodes that cannot match, in /diagnostics and logs."""

from __future__ import annotations

from collections.abc import Callable

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    QoSPresetProfiles,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.topic_endpoint_info import TopicEndpointInfo, TopicEndpointTypeEnum
from rclpy.utilities import try_shutdown
from std_msgs.msg import Float64
from tract_estimator_msgs.msg import TorqueCap, WheelSpeeds

from tract_estimator.ros.node import TractEstimatorNode
from tract_estimator.ros.topic_watch import (
    GRACE_CHECKS,
    Mismatch,
    TopicWatch,
    mismatches,
    type_name,
)
from tract_estimator.runtime import InputName

from .harness import RWD_CONFIG, Probe, Ros, wait_until

CAP_TYPE = 'tract_estimator_msgs/msg/TorqueCap'
T0_NS = 2_000_000_000_000
SPEEDS = (20.0, 20.0, 20.0, 20.0)


def _info(node: str, topic_type: str, qos: QoSProfile, gid: int = 1) -> TopicEndpointInfo:
    return TopicEndpointInfo(node_name=node, node_namespace='/', topic_type=topic_type,
                             endpoint_type=TopicEndpointTypeEnum.SUBSCRIPTION,
                             endpoint_gid=[gid] * 16, qos_profile=qos)


def _graph_qos(**policies: object) -> QoSProfile:
    """A profile as the graph shows one (lease and deadline infinite, as DDS reports them)."""
    shown = QoSPresetProfiles.SYSTEM_DEFAULT.value
    profile = QoSProfile(history=shown.history, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
    profile.deadline = profile.liveliness_lease_duration = rclpy.duration.Infinite
    for name, value in policies.items():
        setattr(profile, name, value)
    return profile


def test_type_name_is_the_graph_name() -> None:
    """A message class's ROS name is the one the graph lists its topics with."""
    assert type_name(TorqueCap) == CAP_TYPE
    assert type_name(Float64) == 'std_msgs/msg/Float64'


def test_mismatches_by_type_and_qos_error_only() -> None:
    """Another type and a QoS error are mismatches; a compatible profile is not."""
    ours = _info('tract_estimator', CAP_TYPE, _graph_qos())
    theirs = [
        _info('good', CAP_TYPE, _graph_qos(), gid=2),
        _info('latched', CAP_TYPE, _graph_qos(durability=DurabilityPolicy.TRANSIENT_LOCAL),
              gid=3),
        _info('typed', 'std_msgs/msg/Float64', _graph_qos(), gid=4),
        _info('_NODE_NAME_UNKNOWN_', 'std_msgs/msg/Float64', _graph_qos(), gid=5),  # not yet
    ]
    found = mismatches('/torque_cap', [ours], True, theirs)
    assert [(item.node, item.kind) for item in found] == [('/latched', 'subscription'),
                                                          ('/typed', 'subscription')]
    assert found[0].reason == 'QoS: Volatile publisher and transient local subscription'
    assert found[0].gid == (3,) * 16
    assert found[1].reason == f'type std_msgs/msg/Float64, not {CAP_TYPE}'
    assert found[0].text() == ('/torque_cap: subscription of /latched cannot match (QoS: '
                               'Volatile publisher and transient local subscription)')
    assert found[0].log_line() == (
        "New subscription discovered on topic '/torque_cap' (/latched), requesting incompatible "
        'QoS. No messages will be sent to it. QoS: Volatile publisher and transient local '
        'subscription; listed in /diagnostics')
    # Our best-effort subscription takes from a reliable publisher: compatible.
    sensor = _info('tract_estimator', 'x/msg/Y',
                   _graph_qos(reliability=ReliabilityPolicy.BEST_EFFORT))
    assert mismatches('/y', [sensor], False, [_info('pub', 'x/msg/Y', _graph_qos())]) == []


def test_with_a_twin_of_the_node_only_what_matches_neither_is_a_mismatch() -> None:
    """Another node of the node's name: an endpoint that matches either is not reported."""
    best_effort = _graph_qos(reliability=ReliabilityPolicy.BEST_EFFORT)
    twin = _info('tract_estimator', 'x/msg/Y', _graph_qos())  # a reliable subscription
    ours = _info('tract_estimator', 'x/msg/Y', best_effort)
    publisher = _info('sensor', 'x/msg/Y', best_effort, gid=7)
    for order in ([twin, ours], [ours, twin]):
        assert mismatches('/y', order, False, [publisher]) == []
    [found] = mismatches('/y', [twin, twin], False, [publisher])
    assert found.reason == 'QoS: Best effort publisher and reliable subscription'


class _Endpoint:
    """A publisher or subscription of the fake graph's node."""

    def __init__(self, graph: _Graph, topic: str, publishes: bool) -> None:
        self.graph, self.topic_name, self.publishes = graph, topic, publishes
        self.msg_type = TorqueCap

    def get_subscription_count(self) -> int:
        return self.graph.matched

    def get_publisher_count(self) -> int:
        return self.graph.matched


class _Graph:
    """The node's side of rclpy's graph API, for the watch: one publisher of /torque_cap."""

    def __init__(self) -> None:
        self.matched = 0
        self.theirs: list[TopicEndpointInfo] = []
        self.fail = False
        self.publishers = [_Endpoint(self, '/torque_cap', True)]
        self.subscriptions: list[_Endpoint] = []

    def get_name(self) -> str:
        return 'tract_estimator'

    def get_namespace(self) -> str:
        return '/'

    def count_subscribers(self, _topic: str) -> int:
        if self.fail:
            raise RuntimeError('graph unavailable')
        return self.matched + len(self.theirs)

    def get_publishers_info_by_topic(self, _topic: str) -> list[TopicEndpointInfo]:
        return [_info('tract_estimator', CAP_TYPE, _graph_qos())]

    def get_subscriptions_info_by_topic(self, _topic: str) -> list[TopicEndpointInfo]:
        return list(self.theirs)


def test_a_mismatch_missing_from_a_few_checks_is_not_new_again() -> None:
    """New once; back after up to GRACE_CHECKS checks without it, not new; after more, new."""
    graph = _Graph()
    watch = TopicWatch(graph)  # type: ignore[arg-type]
    latched = _info('latched', CAP_TYPE, _graph_qos(durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert watch.check() == []
    graph.theirs = [latched]
    assert [item.node for item in watch.check()] == ['/latched']
    assert watch.check() == [] and len(watch.current) == 1
    graph.theirs = []
    for _ in range(GRACE_CHECKS):
        assert watch.check() == [] and watch.current == []
    graph.theirs = [latched]
    assert watch.check() == []  # the same one, back: logged already
    graph.theirs = []
    for _ in range(GRACE_CHECKS + 1):
        watch.check()
    graph.theirs = [latched]
    assert len(watch.check()) == 1  # gone long enough: new again
    graph.matched, graph.theirs = 1, []  # all matched: the counts say so, no query
    assert watch.check() == [] and watch.current == []


def _start(ros: Ros, monkeypatch: pytest.MonkeyPatch) -> tuple[TractEstimatorNode, Probe]:
    # LOCALHOST: a node of a second context (a second DDS participant) must be discovered.
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG),
              '-p', 'diagnostics.period_s:=0.1'])
    node = TractEstimatorNode(context=ros.context)
    probe = ros.probe()
    ros.spin(node, probe.node)
    assert wait_until(probe.connected)
    return node, probe


def _report(probe: Probe, predicate: Callable[[DiagnosticStatus], bool]) -> DiagnosticStatus:
    """The first report from now on whose status satisfies ``predicate``."""
    start = len(probe.diagnostics)

    def found() -> DiagnosticStatus | None:
        for array in probe.diagnostics[start:]:
            status: DiagnosticStatus = array.status[0]
            if predicate(status):
                return status
        return None

    assert wait_until(lambda: found() is not None, 10.0), 'no such report'
    status = found()
    assert status is not None
    return status


def _incompatible(status: DiagnosticStatus) -> str:
    return next(item.value for item in status.values if item.key == 'incompatible endpoints')


def test_a_subscriber_asking_too_much_is_reported_while_it_lasts(
        ros: Ros, monkeypatch: pytest.MonkeyPatch) -> None:
    """A transient-local subscriber of the cap: WARN and named in /diagnostics; gone, none."""
    node, probe = _start(ros, monkeypatch)
    assert _incompatible(_report(probe, lambda status: True)) == 'none'  # the probe matches
    assert list(node.waitables) == []
    probe.publish_inputs(stamp_ns=T0_NS, torque_nm=50.0, gear=3)
    assert wait_until(lambda: node.estimator.stats[InputName.GEAR].received == 1)
    controller = Node('controller', namespace='/ctrl', context=ros.context)
    latched = controller.create_subscription(
        TorqueCap, '/torque_cap', lambda _message: None,
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    try:
        def fed(status: DiagnosticStatus) -> bool:
            for index in range(5):  # wheel speeds through the period: OK, not STALE
                probe.publish_inputs(stamp_ns=T0_NS + index * 10_000_000, speeds_radps=SPEEDS)
            return _incompatible(status) != 'none' and status.level != DiagnosticStatus.STALE

        listed = _report(probe, fed)
        expected = ('/torque_cap: subscription of /ctrl/controller cannot match (QoS: '
                    'Volatile publisher and transient local subscription)')
        assert _incompatible(listed) == expected
        assert listed.level == DiagnosticStatus.OK, listed.message  # about another node
        controller.destroy_subscription(latched)
        assert _report(probe, lambda status: _incompatible(status) == 'none')
    finally:
        controller.destroy_node()


def test_a_watch_that_fails_leaves_the_report_to_go_out(
        ros: Ros, monkeypatch: pytest.MonkeyPatch) -> None:
    """The graph cannot be read: the report still goes out, saying so; no callback error."""
    node, probe = _start(ros, monkeypatch)

    def unavailable() -> list[Mismatch]:
        raise RuntimeError('rmw: graph queries unsupported')

    monkeypatch.setattr(node._topic_watch, 'check', unavailable)
    report = _report(probe, lambda status: _incompatible(status).startswith('unavailable'))
    values = {item.key: item.value for item in report.values}
    assert values['callback errors'] == '0'
    assert node.estimator.stats[InputName.WHEEL_SPEEDS].received == 0


def test_a_publisher_of_another_type_is_found_once(
        ros: Ros, monkeypatch: pytest.MonkeyPatch) -> None:
    """A Float64 publisher on wheel_speeds (another participant): found, new at one check only."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG)])
    node = TractEstimatorNode(context=ros.context)
    watch = TopicWatch(node)
    assert watch.check() == []
    other = Context()
    rclpy.init(context=other, domain_id=ros.domain_id)
    try:
        imu = Node('imu', context=other)
        imu.create_publisher(Float64, '/wheel_speeds', qos_profile_sensor_data)
        new: list[Mismatch] = []

        def found() -> bool:
            new.extend(watch.check())
            return bool(new)

        assert wait_until(found, 10.0)
        [mismatch] = new
        assert mismatch.text() == ('/wheel_speeds: publisher of /imu cannot match (type '
                                   'std_msgs/msg/Float64, not tract_estimator_msgs/msg/'
                                   'WheelSpeeds)')
        assert watch.check() == []  # logged once: not new any more
        assert [item.node for item in watch.current] == ['/imu']
        assert 'Incompatible type' in mismatch.log_line()
        assert WheelSpeeds.__name__ in mismatch.log_line()
        imu.destroy_node()
        assert wait_until(lambda: (watch.check(), watch.current)[1] == [], 10.0)
    finally:
        node.destroy_node()
        try_shutdown(context=other)
