"""Every message crosses a real rclpy publisher and subscription with its topic's QoS."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
import tract_estimator_msgs.msg
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from tests.msgs.interface_table import TOPICS, Topic, message_with_every_field_set
from tests.ros_fixtures import spin_until

QOS_PROFILES = {
    'sensor_data': qos_profile_sensor_data,
    'reliable_last_1': QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE
    ),
}


@pytest.mark.parametrize('topic', TOPICS, ids=[topic.name for topic in TOPICS])
def test_message_crosses_pub_sub(
    topic: Topic,
    make_ros_node: Callable[[str], Node],
    ros_executor: SingleThreadedExecutor,
) -> None:
    """A message published on its topic arrives whole at a subscription in another node."""
    cls = getattr(tract_estimator_msgs.msg, topic.message)
    qos = QOS_PROFILES[topic.qos]
    received: list[Any] = []
    subscription = make_ros_node('listener').create_subscription(
        cls, topic.name, received.append, qos
    )
    publisher = make_ros_node('talker').create_publisher(cls, topic.name, qos)

    def matched() -> bool:
        return publisher.get_subscription_count() == 1 and subscription.get_publisher_count() == 1

    # Best-effort samples sent before the endpoints match are dropped: wait for the match.
    assert spin_until(ros_executor, matched)

    sample = message_with_every_field_set(topic.message)
    publisher.publish(sample)

    assert spin_until(ros_executor, lambda: len(received) > 0)
    assert received == [sample]
    assert publisher.topic_name == f'/{topic.name}'
