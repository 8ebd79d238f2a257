"""The QoS of every topic the node talks on, for the node and for whoever talks to it.

The node (:mod:`tract_estimator.ros.node`) creates its endpoints with these profiles, and the
live player (:mod:`tract_estimator.player.lockstep`) creates its matching ones with the same,
so both sides of a live run agree by construction. ``docs/interfaces.md`` lists them.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

INPUT_QUEUE_DEPTH = 100
"""Depth of the input subscriptions. Still sensor-data QoS (best effort, volatile); the depth is
only the reader's local queue, deeper than the profile's 5 so that a 1 kHz burst survives a
short stall of the executor (a GC pause, a parameter update) without losing samples."""

INPUT_QOS = QoSProfile(
    history=qos_profile_sensor_data.history,
    depth=INPUT_QUEUE_DEPTH,
    reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability)
"""QoS of ``engine_torque``, ``gear`` and ``wheel_speeds``: ``qos_profile_sensor_data``, depth
:data:`INPUT_QUEUE_DEPTH`."""

OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
"""QoS of ``wheel_loads``, ``traction_state`` and ``torque_cap``: reliable, keep last 1."""

DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
"""QoS of ``/diagnostics``: reliable, keep last 10 (as diagnostic_updater)."""

CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
"""QoS of ``/clock``: best effort, keep last 1, what rclpy's ``TimeSource`` subscribes with
(and rclcpp's ``ClockQoS``) when the node runs with ``use_sim_time``."""
