"""The record of what the estimator publishes for one wheel-speed sample.

:class:`OutputRecord` is the one description of the estimator's answer that every consumer
shares: the node turns it into messages, offline replay into CDR bytes, the summaries, CSV files
and plots read it, and a traction controller in ``tract prototype`` gets it as its view of the
estimator. A record decoded from a live node's messages equals, field for field, the one the
same inputs give in process. Which message field carries which attribute is described once, in
:mod:`tract_estimator.messages.outputs`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from tract_estimator.core.friction import FrictionSource

WheelQuad = tuple[float, float, float, float]
"""Four per-wheel values: front_left, front_right, rear_left, rear_right."""


class Status(IntEnum):
    """Status of an output; values are those of ``TractionState.msg``."""

    OK = 0
    STALE = 1
    INVALID = 2


@dataclass(frozen=True, slots=True)
class OutputRecord:
    """Everything published for one wheel-speed sample, plus the inputs the estimate used.

    Attributes:
        stamp_ns: Header stamp of the wheel-speed sample, and of every output [ns].
        status: OK, STALE or INVALID (``TractionState.status``).
        wheel_loads_n: Expected tire normal loads [N] (``WheelLoads``).
        drive_force_n: Ground force the torque and gear put on the road if the tires grip [N].
        traction_limit_n: Largest drive force the driven wheels can transmit now [N], signed
            in the direction of the drive force.
        margin: ``1 - drive_force_n / traction_limit_n``; negative beyond the limit.
        speed_mps: Vehicle speed estimate [m/s].
        accel_mps2: Longitudinal acceleration used for load transfer [m/s^2].
        friction_coefficient: The peak tire-road mu the limit and cap use.
        slip_ratio: Slip ratio of each wheel against the speed estimate.
        torque_cap_nm: The published cap [N m] (``TorqueCap.max_torque_nm``): the largest
            engine torque within the limit in the engaged gear; the fallback while STALE;
            ``inf`` in neutral.
        cap_active: Whether the torque the estimate used exceeds the cap.
        engine_torque_nm: The engine torque the estimate used [N m]; not published (a live
            player fills in the last one it sent).
        gear: The gear the estimate used; not published (likewise).
        friction_std: 1-sigma of ``friction_coefficient`` (``FrictionEstimate``).
        friction_lower_bound: Largest ``|F_x| / F_z`` a driven tire showed recently.
        friction_utilization: ``|F_x| / (mu F_z)`` of the most used driven axle now.
        friction_source: What ``friction_coefficient`` rests on.
    """

    stamp_ns: int
    status: Status
    wheel_loads_n: WheelQuad
    drive_force_n: float
    traction_limit_n: float
    margin: float
    speed_mps: float
    accel_mps2: float
    friction_coefficient: float
    slip_ratio: WheelQuad
    torque_cap_nm: float
    cap_active: bool
    engine_torque_nm: float
    gear: int
    friction_std: float
    friction_lower_bound: float
    friction_utilization: float
    friction_source: FrictionSource
