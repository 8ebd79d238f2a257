"""rclpy's ``Node`` with the types rclpy 7.1 leaves off two of its methods.

rclpy ships ``py.typed``, but ``Node.get_logger`` and ``Node.destroy_node`` have no
annotations, so a strictly checked subclass cannot call them. :class:`TypedNode` adds the types
and nothing else; the nodes of this package (``tract_estimator``, ``tract_can_bridge``) derive
from it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rclpy.node import Node

if TYPE_CHECKING:
    from rclpy.impl.rcutils_logger import RcutilsLogger

__all__ = ['TypedNode']


class TypedNode(Node):
    """An rclpy ``Node`` whose ``get_logger`` and ``destroy_node`` are typed."""

    def get_logger(self) -> RcutilsLogger:
        """The node's logger."""
        # Called on the base class: mypy's exemption of rclpy's unannotated functions
        # (pyproject.toml) goes by the class a method is called on.
        logger: RcutilsLogger = Node.get_logger(self)
        return logger

    def destroy_node(self) -> None:
        """Destroy the node's endpoints, timers and handle."""
        Node.destroy_node(self)
