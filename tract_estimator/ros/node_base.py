"""rclpy's ``Node`` with the types rclpy 7.1 leaves off two of its methods, and a choice.

rclpy ships ``py.typed``, but ``Node.get_logger`` and ``Node.destroy_node`` have no
annotations, so a strictly checked subclass cannot call them. :class:`TypedNode` adds the types;
the nodes of this package (``tract_estimator``, ``tract_can_bridge``) derive from it.

The choice: :attr:`TypedNode.QOS_EVENT_HANDLERS`, whether the node's publishers and
subscriptions get rclpy's default QoS-event handlers (``tract_estimator`` sets it False and
watches its topics itself: :mod:`tract_estimator.ros.topic_watch`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

if TYPE_CHECKING:
    from rclpy.impl.rcutils_logger import RcutilsLogger
    from rclpy.publisher import Publisher
    from rclpy.subscription import Subscription

__all__ = ['TypedNode']


class TypedNode(Node):
    """An rclpy ``Node`` whose ``get_logger`` and ``destroy_node`` are typed."""

    QOS_EVENT_HANDLERS: ClassVar[bool] = True
    """Whether a publisher or subscription created without ``event_callbacks`` gets rclpy's
    default QoS-event handlers (a log line on an incompatible QoS or type). Each handler is a
    waitable in every wait set the executor builds (``BENCHMARKS.md``). False: none, for every
    endpoint of the node, those rclpy creates itself included (``/parameter_events``, and
    ``/clock`` with ``use_sim_time``). ``event_callbacks`` given explicitly are used as given
    (with their own ``use_default_callbacks``, True unless set: rclpy's defaults then fill the
    events they leave unset)."""

    def create_publisher(self, *arguments: Any, **options: Any) -> Publisher:
        """Create a publisher as rclpy does, with :attr:`QOS_EVENT_HANDLERS` applied."""
        if not self.QOS_EVENT_HANDLERS and options.get('event_callbacks') is None:
            options['event_callbacks'] = PublisherEventCallbacks(use_default_callbacks=False)
        publisher: Publisher = Node.create_publisher(self, *arguments, **options)
        return publisher

    def create_subscription(self, *arguments: Any, **options: Any) -> Subscription:
        """Create a subscription as rclpy does, with :attr:`QOS_EVENT_HANDLERS` applied."""
        if not self.QOS_EVENT_HANDLERS and options.get('event_callbacks') is None:
            options['event_callbacks'] = SubscriptionEventCallbacks(
                use_default_callbacks=False)
        subscription: Subscription = Node.create_subscription(self, *arguments, **options)
        return subscription

    def get_logger(self) -> RcutilsLogger:
        """The node's logger."""
        # Called on the base class: mypy's exemption of rclpy's unannotated functions
        # (pyproject.toml) goes by the class a method is called on.
        logger: RcutilsLogger = Node.get_logger(self)
        return logger

    def destroy_node(self) -> None:
        """Destroy the node's endpoints, timers and handle."""
        Node.destroy_node(self)
