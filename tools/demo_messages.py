"""Publish one sample of each tract_estimator_msgs message through rclpy and print it.

A check of the installation from end to end: one node publishes each of the six messages on
the topic that interfaces.md gives it, with that topic's QoS (sensor data for the inputs,
reliable keep-last-1 for the outputs); a second node in the same process subscribes and prints
every message as it arrives. The values are plausible for a 1500 kg rear-wheel-drive car in
second gear at 10 m/s, but made up: the estimator itself does not run here.

Run it with the virtual environment's interpreter (``make demo`` does)::

    .venv/bin/python tools/demo_messages.py
"""

from __future__ import annotations

import functools
import sys
import time
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.utilities import get_rmw_implementation_identifier
from std_msgs.msg import Header
from tract_estimator_msgs.msg import (
    EngineTorque,
    GearState,
    TorqueCap,
    TractionState,
    WheelLoads,
    WheelSpeeds,
)

TIMEOUT_SEC = 10.0

OUTPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE
)


def sample_messages(header: Header) -> dict[str, tuple[Any, QoSProfile]]:
    """Return one message per topic, each with its topic's QoS, all stamped with ``header``.

    Args:
        header: Stamp and frame shared by the six messages.

    Returns:
        The message and QoS profile of each topic, keyed by topic name, inputs first.
    """
    return {
        'engine_torque': (EngineTorque(header=header, torque_nm=180.0), qos_profile_sensor_data),
        'gear': (GearState(header=header, gear=2), qos_profile_sensor_data),
        'wheel_speeds': (
            WheelSpeeds(
                header=header,
                front_left=31.25,
                front_right=31.25,
                rear_left=31.6,
                rear_right=31.6,
            ),
            qos_profile_sensor_data,
        ),
        'wheel_loads': (
            WheelLoads(
                header=header,
                front_left=3782.0,
                front_right=3782.0,
                rear_left=3575.5,
                rear_right=3575.5,
            ),
            OUTPUT_QOS,
        ),
        'traction_state': (
            TractionState(
                header=header,
                drive_force_n=4055.9,
                traction_limit_n=5720.8,
                margin=0.291,
                speed_mps=10.0,
                accel_mps2=2.0,
                friction_coefficient=0.8,
                slip_ratio=[0.0, 0.0, 0.0112, 0.0112],
                status=TractionState.STATUS_OK,
            ),
            OUTPUT_QOS,
        ),
        'torque_cap': (TorqueCap(header=header, max_torque_nm=253.9, active=False), OUTPUT_QOS),
    }


def describe(msg: Any, prefix: str = '') -> list[str]:
    """Return one ``field: value`` line per leaf field of a message, nested fields dotted.

    Args:
        msg: A generated ROS message instance.
        prefix: Dotted path of ``msg`` inside the message being printed.

    Returns:
        The lines, in field order.
    """
    lines = []
    for field in msg.get_fields_and_field_types():
        value = getattr(msg, field)
        if hasattr(value, 'get_fields_and_field_types'):
            lines += describe(value, f'{prefix}{field}.')
        else:
            shown = value.tolist() if hasattr(value, 'tolist') else value
            lines.append(f'{prefix}{field}: {shown!r}')
    return lines


def main() -> int:
    """Publish, receive and print the six messages.

    Returns:
        The process exit status: 0 when all six arrived within ``TIMEOUT_SEC``, else 1.
    """
    rclpy.init()
    try:
        return _exchange_messages()
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    finally:
        rclpy.try_shutdown()


def _exchange_messages() -> int:
    """Run the publisher and subscriber nodes in the default context; see ``main``."""
    talker = rclpy.create_node('demo_talker')
    listener = rclpy.create_node('demo_listener')
    executor = SingleThreadedExecutor()
    executor.add_node(talker)
    executor.add_node(listener)

    header = Header(stamp=Time(sec=1_700_000_000, nanosec=250_000_000), frame_id='base_link')
    samples = sample_messages(header)
    received: dict[str, Any] = {}

    def on_message(topic: str, msg: Any) -> None:
        if topic in received:
            return
        received[topic] = msg
        best_effort = samples[topic][1].reliability == ReliabilityPolicy.BEST_EFFORT
        qos_name = 'sensor data QoS' if best_effort else 'reliable, keep last 1'
        print(f'\n{topic}  (tract_estimator_msgs/msg/{type(msg).__name__}, {qos_name})')
        for line in describe(msg):
            print(f'  {line}')

    publishers = {}
    for topic, (msg, qos) in samples.items():
        listener.create_subscription(type(msg), topic, functools.partial(on_message, topic), qos)
        publishers[topic] = talker.create_publisher(type(msg), topic, qos)

    print(
        'tract_estimator_msgs over rclpy: '
        f'{get_rmw_implementation_identifier()}, '
        f'ROS_DOMAIN_ID {talker.context.get_domain_id()}'
    )
    print('Sample values, made up for the demonstration (the estimator is not running).')

    # Best-effort samples sent before the endpoints match are lost, so send again until each
    # topic has delivered one; on_message prints only the first that arrives.
    deadline = time.monotonic() + TIMEOUT_SEC
    while len(received) < len(samples) and time.monotonic() < deadline:
        for topic, publisher in publishers.items():
            if topic not in received and publisher.get_subscription_count() > 0:
                publisher.publish(samples[topic][0])
        executor.spin_once(timeout_sec=0.05)

    missing = [topic for topic in samples if topic not in received]
    print(f'\nReceived {len(received)} of {len(samples)} messages.')
    if missing:
        print(f'Nothing arrived on: {", ".join(missing)}', file=sys.stderr)

    executor.shutdown()
    for node in (talker, listener):
        node.destroy_node()
    return 1 if missing else 0


if __name__ == '__main__':
    sys.exit(main())
