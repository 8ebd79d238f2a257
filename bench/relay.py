"""``python -m bench.relay``: the bare rclpy relay the node's latency is compared with.

It is the node without the node's own work: the same QoS (:data:`INPUT_QOS` in,
:data:`OUTPUT_QOS` out, imported from the node), the same SingleThreadedExecutor, raw
subscriptions of the same three inputs, and per ``wheel_speeds`` message one message on each of
the node's output topics (:data:`~tract_estimator.messages.outputs.OUTPUTS`, in its order) of
the same type and the same size in bytes as the node's: the wheel speeds' header (stamp and
frame id) followed by the output's fields as zeros, spliced from bytes prepared per frame id
length. ``engine_torque`` and ``gear`` are taken and dropped. What the node does beyond this
(decoding, the estimator, encoding, diagnostics) is what the benchmark's ratios show.

It is a bare rclpy node: its publishers and subscriptions have rclpy's default QoS-event
handlers, which the node does without (``docs/node.md``). ``--lean`` (:class:`LeanRelay`) leaves
them out as the node does, so that the benchmark can also show what the node's own work costs
against a relay without them.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import try_shutdown
from tract_estimator_msgs.msg import EngineTorque, GearState, WheelSpeeds

from tract_estimator.messages.cdr import encode
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.ros.conversions import OUTPUT_MESSAGE_TYPES
from tract_estimator.ros.node_base import TypedNode
from tract_estimator.ros.qos import INPUT_QOS, OUTPUT_QOS

if TYPE_CHECKING:
    from rclpy.context import Context

_HEADER_FIXED = 16
"""Encapsulation, ``sec``, ``nanosec`` and the frame id's length [bytes]."""


def _tails(frame_id_size: int) -> list[bytes]:
    """Each output's bytes after a frame id of ``frame_id_size`` bytes (NUL included)."""
    frame_id = 'x' * (frame_id_size - 1)
    tails = []
    for output in OUTPUTS:
        data = encode(output.layout, 0, frame_id, (0,) * sum(
            field.count for field in output.layout.fields))
        tails.append(data[_HEADER_FIXED + frame_id_size:])
    return tails


class Relay(TypedNode):
    """wheel_speeds in, every output topic out with the header copied; the rest dropped."""

    def __init__(self, context: Context | None = None) -> None:
        """Create the subscriptions and the publishers (in ``context``: rclpy's default)."""
        super().__init__('bench_relay', context=context)
        self._output_publishers = [self.create_publisher(OUTPUT_MESSAGE_TYPES[output.type_name],
                                                  output.topic, OUTPUT_QOS).publish
                            for output in OUTPUTS]
        self._tails: dict[int, list[bytes]] = {}
        for message_type, topic, callback in (
                (EngineTorque, 'engine_torque', self._drop), (GearState, 'gear', self._drop),
                (WheelSpeeds, 'wheel_speeds', self._relay)):
            self.create_subscription(message_type, topic, callback, INPUT_QOS, raw=True)

    def _drop(self, data: bytes) -> None:
        """Take an input and do nothing with it."""

    def _relay(self, data: bytes) -> None:
        size = int.from_bytes(data[12:_HEADER_FIXED], 'little')
        if size < 1:
            return
        tails = self._tails.get(size)
        if tails is None:
            tails = self._tails[size] = _tails(size)
        header = data[:_HEADER_FIXED + size]
        for publish, tail in zip(self._output_publishers, tails, strict=True):
            publish(header + tail)


class LeanRelay(Relay):
    """The relay without any QoS-event handler, as the node (no report timer, though)."""

    QOS_EVENT_HANDLERS = False


def main() -> int:
    """Spin the relay (``--lean``: :class:`LeanRelay`) until SIGINT."""
    rclpy.init(args=sys.argv)
    lean = '--lean' in sys.argv[1:sys.argv.index('--ros-args') if '--ros-args' in sys.argv
                                else len(sys.argv)]
    node = LeanRelay() if lean else Relay()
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
