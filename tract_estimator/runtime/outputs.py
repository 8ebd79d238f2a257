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
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.friction import FrictionSource

WheelQuad = tuple[float, float, float, float]
"""Four per-wheel values: front_left, front_right, rear_left, rear_right."""


class Status(IntEnum):
    """Status of an output; values are those of ``TractionState.msg``."""

    OK = 0
    STALE = 1
    INVALID = 2


@dataclass(slots=True)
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

    stamp_ns: Final[int]
    status: Final[Status]
    wheel_loads_n: Final[WheelQuad]
    drive_force_n: Final[float]
    traction_limit_n: Final[float]
    margin: Final[float]
    speed_mps: Final[float]
    accel_mps2: Final[float]
    friction_coefficient: Final[float]
    slip_ratio: Final[WheelQuad]
    torque_cap_nm: Final[float]
    cap_active: Final[bool]
    engine_torque_nm: Final[float]
    gear: Final[int]
    friction_std: Final[float]
    friction_lower_bound: Final[float]
    friction_utilization: Final[float]
    friction_source: Final[FrictionSource]

    def __init__(self, stamp_ns: int, status: Status, wheel_loads_n: WheelQuad,
                 drive_force_n: float, traction_limit_n: float, margin: float, speed_mps: float,
                 accel_mps2: float, friction_coefficient: float, slip_ratio: WheelQuad,
                 torque_cap_nm: float, cap_active: bool, engine_torque_nm: float, gear: int,
                 friction_std: float, friction_lower_bound: float, friction_utilization: float,
                 friction_source: FrictionSource) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.stamp_ns = stamp_ns
        self.status = status
        self.wheel_loads_n = wheel_loads_n
        self.drive_force_n = drive_force_n
        self.traction_limit_n = traction_limit_n
        self.margin = margin
        self.speed_mps = speed_mps
        self.accel_mps2 = accel_mps2
        self.friction_coefficient = friction_coefficient
        self.slip_ratio = slip_ratio
        self.torque_cap_nm = torque_cap_nm
        self.cap_active = cap_active
        self.engine_torque_nm = engine_torque_nm
        self.gear = gear
        self.friction_std = friction_std
        self.friction_lower_bound = friction_lower_bound
        self.friction_utilization = friction_utilization
        self.friction_source = friction_source


register_pickling(globals())
