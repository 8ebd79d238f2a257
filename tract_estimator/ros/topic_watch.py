"""Endpoints on the node's topics that can never match one of the node's: type or QoS.

rclpy gives every publisher and subscription two QoS-event handlers by default (incompatible
QoS, incompatible type), which log a line when DDS discovers an endpoint it cannot match. Each
is a waitable in every wait set the executor builds, ~9 us per handler and wake-up: for the
node's nine endpoints, a third of its CPU at 1 kHz (``BENCHMARKS.md``). The node creates
none (:attr:`~tract_estimator.ros.node_base.TypedNode.QOS_EVENT_HANDLERS`) and looks at the ROS
graph instead, at each ``/diagnostics`` report (:class:`TopicWatch`):

* per endpoint of the node, the number DDS matched it with against the number on the graph
  (two counts, ~10-15 us for both): all matched, nothing more to do;
* otherwise, the other nodes' endpoints of the topic (``get_*_info_by_topic``) against the
  node's own as the graph shows it: another type, or a QoS that
  :func:`rclpy.qos.qos_check_compatible` calls an error (an endpoint just discovered but not
  yet matched is neither, and is not reported).

What it finds goes into the report (key ``incompatible endpoints``, which leaves the traction
status's level alone: it is about other nodes, not the estimate) while it lasts, and is logged
once when it appears, in rclpy's words. Not seen: an endpoint whose node the graph never
names (a DDS application that is no ROS node), and a topic remapped in a chain (``a:=b`` and
``b:=c``: rclpy's graph queries remap the remapped name again).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rclpy.qos import QoSCompatibility, QoSProfile, qos_check_compatible

if TYPE_CHECKING:
    from rclpy.node import Node
    from rclpy.topic_endpoint_info import TopicEndpointInfo

__all__ = ['GRACE_CHECKS', 'UNKNOWN_NODE_NAME', 'Mismatch', 'TopicWatch', 'mismatches',
           'type_name']

UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
"""What the graph names the node of an endpoint discovered before its node's own information
(rmw_dds_common): such an endpoint is looked at again at the next check."""

GRACE_CHECKS = 3
"""A mismatch missing from up to this many checks in a row (discovery still settling, its node
not yet named) and then back is the same mismatch: logged once, not again."""

_Key = tuple[str, tuple[int, ...], str]


@dataclass(frozen=True, slots=True)
class Mismatch:
    """Another node's endpoint on one of the node's topics that cannot match the node's.

    Attributes:
        topic: The topic's fully resolved name.
        node: The other endpoint's node, fully qualified.
        kind: What the other endpoint is: ``subscription`` or ``publisher``.
        reason: ``type <its type>, not <ours>``, or ``QoS: <rmw's reasons>``.
        gid: The other endpoint's global id.
    """

    topic: str
    node: str
    kind: str
    reason: str
    gid: tuple[int, ...]

    def text(self) -> str:
        """One line for /diagnostics and the log."""
        return f'{self.topic}: {self.kind} of {self.node} cannot match ({self.reason})'

    def log_line(self) -> str:
        """The warning logged when it appears, as rclpy's default event handlers word it."""
        receive = ('No messages will be sent to it' if self.kind == 'subscription'
                   else 'No messages will be received from it')
        if self.reason.startswith('type '):
            return (f"Incompatible type on topic '{self.topic}' ({self.kind} of {self.node}, "
                    f'{self.reason}): {receive.lower()}; listed in /diagnostics')
        offering = 'requesting' if self.kind == 'subscription' else 'offering'
        return (f"New {self.kind} discovered on topic '{self.topic}' ({self.node}), "
                f'{offering} incompatible QoS. {receive}. {self.reason}; listed in '
                '/diagnostics')


def type_name(message_type: Any) -> str:
    """The ROS name of an rclpy message class: ``std_msgs/msg/Float64``."""
    module = str(message_type.__module__).split('.')
    return f'{module[0]}/{module[1]}/{message_type.__name__}'


def _qualified(namespace: str, name: str) -> str:
    return f'{namespace.rstrip("/")}/{name}'


def _qos_error(publisher: QoSProfile, subscription: QoSProfile) -> str | None:
    """The reasons rmw gives why the two cannot match; None if they can or it cannot tell."""
    compatibility, reason = qos_check_compatible(publisher, subscription)
    if compatibility != QoSCompatibility.ERROR:
        return None
    return '; '.join(part.strip().removeprefix('ERROR: ') for part in reason.split(';')
                     if part.strip().startswith('ERROR'))


def mismatches(topic: str, ours: Sequence[TopicEndpointInfo], ours_publishes: bool,
               theirs: Iterable[TopicEndpointInfo]) -> list[Mismatch]:
    """The endpoints of ``theirs`` that can match none of ``ours`` (as the graph shows them).

    ``ours``: the node's endpoint on ``topic``, as the graph lists it under the node's name;
    several if another node has the same name (which the node warns about at start): then an
    endpoint is a mismatch only if it can match none of them. ``ours_publishes``: ``ours`` are
    publishers and ``theirs`` subscriptions, or the reverse. A QoS whose compatibility rmw
    cannot tell (a ``WARNING``) is not a mismatch, nor an endpoint whose node the graph does not
    name yet.
    """
    kind = 'subscription' if ours_publishes else 'publisher'
    found = []
    for info in theirs:
        if info.node_name == UNKNOWN_NODE_NAME or not ours:
            continue
        reasons = []
        for own in ours:
            if info.topic_type != own.topic_type:
                reasons.append(f'type {info.topic_type}, not {own.topic_type}')
                continue
            publisher, subscription = (own, info) if ours_publishes else (info, own)
            error = _qos_error(publisher.qos_profile, subscription.qos_profile)
            if error is None:
                break  # it can match this one
            reasons.append(f'QoS: {error}')
        else:
            found.append(Mismatch(topic, _qualified(info.node_namespace, info.node_name), kind,
                                  reasons[0], tuple(info.endpoint_gid)))
    return found


@dataclass(frozen=True, slots=True)
class _Endpoint:
    topic: str
    type_name: str
    publishes: bool
    matched: int


class TopicWatch:
    """The node's publishers and subscriptions against the graph (see the module).

    Args:
        node: The node whose endpoints are watched (all of them, as they are at each check:
            ``/clock`` appears with ``use_sim_time``).
    """

    def __init__(self, node: Node) -> None:
        """Nothing found yet."""
        self._node = node
        self._current: dict[_Key, Mismatch] = {}
        self._last_seen: dict[_Key, int] = {}
        self._checks = 0

    @property
    def current(self) -> list[Mismatch]:
        """What the last check found."""
        return list(self._current.values())

    def check(self) -> list[Mismatch]:
        """Look at the graph now; the mismatches not seen in the last :data:`GRACE_CHECKS`.

        The node calls it from its report, in its default (mutually exclusive) callback group:
        never at the same time as rclpy's TimeSource creating or destroying ``/clock``.
        """
        self._checks += 1
        found: dict[_Key, Mismatch] = {}
        for endpoint in self._endpoints():
            for mismatch in self._check(endpoint):
                found[(mismatch.topic, mismatch.gid, mismatch.reason)] = mismatch
        new = [mismatch for key, mismatch in found.items()
               if self._checks - self._last_seen.get(key, -GRACE_CHECKS - 1) > GRACE_CHECKS + 1]
        for key in found:
            self._last_seen[key] = self._checks
        self._last_seen = {key: seen for key, seen in self._last_seen.items()
                           if self._checks - seen <= GRACE_CHECKS + 1}
        self._current = found
        return new

    def _endpoints(self) -> Sequence[_Endpoint]:
        node = self._node
        endpoints = [_Endpoint(publisher.topic_name, type_name(publisher.msg_type), True,
                               publisher.get_subscription_count())
                     for publisher in node.publishers]
        endpoints += [_Endpoint(subscription.topic_name, type_name(subscription.msg_type),
                                False, subscription.get_publisher_count())
                      for subscription in node.subscriptions]
        return endpoints

    def _check(self, endpoint: _Endpoint) -> list[Mismatch]:
        node = self._node
        topic = endpoint.topic
        on_graph = (node.count_subscribers(topic) if endpoint.publishes
                    else node.count_publishers(topic))
        if on_graph <= endpoint.matched:
            return []  # every endpoint on the graph is matched with this one
        own_name, own_namespace = node.get_name(), node.get_namespace()

        def own(info: TopicEndpointInfo) -> bool:
            return bool(info.node_name == own_name and info.node_namespace == own_namespace)

        same_side = (node.get_publishers_info_by_topic(topic) if endpoint.publishes
                     else node.get_subscriptions_info_by_topic(topic))
        ours = [info for info in same_side
                if own(info) and info.topic_type == endpoint.type_name]
        if not ours:  # not on the graph yet
            return []
        other_side = (node.get_subscriptions_info_by_topic(topic) if endpoint.publishes
                      else node.get_publishers_info_by_topic(topic))
        return mismatches(topic, ours, endpoint.publishes,
                          [info for info in other_side if not own(info)])
