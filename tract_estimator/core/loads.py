"""Tire normal loads at an operating point (Gillespie eqs 1-7, 2-14 .. 2-18b).

Static loads, plus longitudinal transfer from acceleration, grade and drag, plus the
transverse shift that drive torque causes through a solid drive axle, on both axles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.model import VehicleModel

WHEEL_NAMES = ('front_left', 'front_right', 'rear_left', 'rear_right')
"""Wheel order used by every per-wheel tuple and message of the package."""


@dataclass(slots=True)
class WheelLoads:
    """Normal load on each tire [N]."""

    front_left_n: Final[float]
    front_right_n: Final[float]
    rear_left_n: Final[float]
    rear_right_n: Final[float]

    def __init__(self, front_left_n: float, front_right_n: float, rear_left_n: float,
                 rear_right_n: float) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.front_left_n = front_left_n
        self.front_right_n = front_right_n
        self.rear_left_n = rear_left_n
        self.rear_right_n = rear_right_n

    @property
    def front_axle_n(self) -> float:
        """Front axle load W_f [N]."""
        return self.front_left_n + self.front_right_n

    @property
    def rear_axle_n(self) -> float:
        """Rear axle load W_r [N]."""
        return self.rear_left_n + self.rear_right_n

    @property
    def total_n(self) -> float:
        """Sum of the four loads [N]: W cos(theta) at any operating point."""
        return self.front_axle_n + self.rear_axle_n

    def as_tuple(self) -> tuple[float, float, float, float]:
        """The loads in :data:`WHEEL_NAMES` order [N]."""
        return (self.front_left_n, self.front_right_n, self.rear_left_n, self.rear_right_n)

    def as_dict(self) -> dict[str, float]:
        """The loads keyed by wheel name [N]."""
        return dict(zip(WHEEL_NAMES, self.as_tuple(), strict=True))


def front_axle_load_n(model: VehicleModel, drive_force_n: float, *, direction: int = 1,
                      speed_mps: float = 0.0) -> float:
    """Front axle load W_f [N] under a total ground drive force ``drive_force_n`` [N].

    Moments about the rear contact patch (eq 1-7) with the inertial force M a_x, the grade
    component and drag acting at CG height h:
    ``W_f = (W cos(theta) c - h (M a_x + W sin(theta) + D_A)) / L`` where
    ``(M + M_nd) a_x = F_x - R_x - D_A - W sin(theta)``. With no road load this is the book's
    ``W_f = W c/L - W (a_x/g)(h/L)``.
    """
    pitch = model.pitch_slope * drive_force_n + model.pitch_offset_n(direction, speed_mps)
    return (model.weight_normal_n * model.cg_to_rear_axle_m
            - model.cg_height_m * pitch) / model.wheelbase_m


def wheel_loads(model: VehicleModel, drive_force_n: float, *, direction: int = 1,
                speed_mps: float = 0.0) -> WheelLoads:
    """Normal load on each tire [N] under a total ground drive force ``drive_force_n`` [N].

    ``direction`` is the direction of travel (+1 forward, -1 backward) that road load opposes;
    ``speed_mps`` the speed magnitude for drag. The transverse shift is linear in the drive
    torque, eq 2-18b on a solid rear drive axle, its mirror on a solid front drive axle, and
    the opposite shift across the other axle, so the four loads always sum to W cos(theta).
    """
    front_axle = front_axle_load_n(model, drive_force_n, direction=direction,
                                   speed_mps=speed_mps)
    rear_axle = model.weight_normal_n - front_axle
    front_shift = model.front.lateral_shift_per_n * drive_force_n
    rear_shift = model.rear.lateral_shift_per_n * drive_force_n
    return WheelLoads(
        front_left_n=0.5 * front_axle + front_shift,
        front_right_n=0.5 * front_axle - front_shift,
        rear_left_n=0.5 * rear_axle + rear_shift,
        rear_right_n=0.5 * rear_axle - rear_shift,
    )


register_pickling(globals())
