"""``python -m bench.relay``: the bare rclpy relay the node's latency is compared with.

Subscribes ``wheel_speeds`` and publishes one ``torque_cap`` per message carrying its header
(stamp and frame id), with the node's QoS (inputs sensor data at the node's depth, output
reliable keep-last 1) on a SingleThreadedExecutor, and does nothing else.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import try_shutdown
from tract_estimator_msgs.msg import TorqueCap, WheelSpeeds

from tract_estimator.ros.qos import INPUT_QOS, OUTPUT_QOS


class Relay(Node):
    """wheel_speeds in, torque_cap out, stamp copied."""

    def __init__(self) -> None:
        """Create the subscription and the publisher."""
        super().__init__('bench_relay')
        self._publisher = self.create_publisher(TorqueCap, 'torque_cap', OUTPUT_QOS)
        self.create_subscription(WheelSpeeds, 'wheel_speeds', self._relay, INPUT_QOS)

    def _relay(self, msg: WheelSpeeds) -> None:
        self._publisher.publish(TorqueCap(header=msg.header, max_torque_nm=0.0, active=False))


def main() -> int:
    """Spin the relay until SIGINT."""
    rclpy.init(args=sys.argv)
    node = Relay()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        Node.destroy_node(node)  # rclpy's own, unannotated: called on its class (pyproject.toml)
        try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
