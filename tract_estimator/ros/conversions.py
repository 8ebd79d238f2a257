"""Every conversion between ROS messages and the estimator's samples and outputs.

Stamps are integer nanoseconds on the estimator side. A publisher that leaves its header stamp
at zero gets the receipt time instead (``receipt_ns``, the node clock: sim time when
``use_sim_time`` is set), so that timeouts still work for such inputs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time
from std_msgs.msg import Header
from tract_estimator_msgs.msg import TorqueCap, TractionState, WheelLoads

from tract_estimator.runtime import GearSample, TorqueSample, WheelSpeedSample

if TYPE_CHECKING:
    from tract_estimator_msgs.msg import EngineTorque, GearState, WheelSpeeds

    from tract_estimator.runtime import EstimatorOutput

_NS_PER_S = 1_000_000_000


def stamp_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * _NS_PER_S + int(stamp.nanosec)


def time_msg(nanoseconds: int) -> Time:
    """Integer nanoseconds as a ``builtin_interfaces/Time``."""
    seconds, remainder = divmod(nanoseconds, _NS_PER_S)
    return Time(sec=seconds, nanosec=remainder)


def sample_stamp_ns(header: Header, receipt_ns: int) -> int:
    """The header stamp [ns], or ``receipt_ns`` when the publisher left it at zero."""
    stamp = stamp_ns(header.stamp)
    return stamp if stamp != 0 else receipt_ns


def torque_sample(msg: EngineTorque, receipt_ns: int) -> TorqueSample:
    """An EngineTorque message as a TorqueSample."""
    return TorqueSample(stamp_ns=sample_stamp_ns(msg.header, receipt_ns),
                        torque_nm=float(msg.torque_nm))


def gear_sample(msg: GearState, receipt_ns: int) -> GearSample:
    """A GearState message as a GearSample."""
    return GearSample(stamp_ns=sample_stamp_ns(msg.header, receipt_ns), gear=int(msg.gear))


def wheel_speed_sample(msg: WheelSpeeds, receipt_ns: int) -> WheelSpeedSample:
    """A WheelSpeeds message as a WheelSpeedSample."""
    return WheelSpeedSample(
        stamp_ns=sample_stamp_ns(msg.header, receipt_ns),
        wheel_speeds_radps=(float(msg.front_left), float(msg.front_right),
                            float(msg.rear_left), float(msg.rear_right)))


def output_header(output: EstimatorOutput, frame_id: str) -> Header:
    """The header of every output of one wheel-speed sample: its stamp and frame."""
    return Header(stamp=time_msg(output.stamp_ns), frame_id=frame_id)


def wheel_loads_msg(output: EstimatorOutput, header: Header) -> WheelLoads:
    """The expected tire normal loads [N] of an output."""
    loads = output.estimate.loads
    return WheelLoads(header=header, front_left=loads.front_left_n,
                      front_right=loads.front_right_n, rear_left=loads.rear_left_n,
                      rear_right=loads.rear_right_n)


def traction_state_msg(output: EstimatorOutput, header: Header) -> TractionState:
    """Drive force, traction limit, margin, speed, acceleration, mu, slip and status."""
    estimate = output.estimate
    return TractionState(
        header=header,
        drive_force_n=estimate.drive_force_n,
        traction_limit_n=estimate.limit.force_n,
        margin=estimate.margin,
        speed_mps=estimate.speed_mps,
        accel_mps2=estimate.accel_mps2,
        friction_coefficient=output.friction_coefficient,
        slip_ratio=[float(ratio) for ratio in estimate.slip_ratio],
        status=int(output.status))


def torque_cap_msg(output: EstimatorOutput, header: Header) -> TorqueCap:
    """The published cap [N m] and whether the measured torque exceeds it.

    The cap is ``inf`` in neutral (no torque reaches the wheels) and the fallback while STALE.
    """
    return TorqueCap(header=header, max_torque_nm=output.torque_cap_nm,
                     active=output.cap_active)
