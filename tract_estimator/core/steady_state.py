"""Steady-state traction limits of a vehicle: what ``tract limits`` reports."""

from __future__ import annotations

from dataclasses import dataclass

from tract_estimator.core.cap import torque_cap_nm
from tract_estimator.core.drive import accel_mps2
from tract_estimator.core.limits import TractionLimit, traction_limit
from tract_estimator.core.loads import WheelLoads, wheel_loads
from tract_estimator.core.model import VehicleModel


@dataclass(frozen=True, slots=True)
class SteadyStateLimits:
    """The forward traction limit from standstill and what it implies.

    Attributes:
        limit: The traction-limited drive force and what limits it.
        max_accel_mps2: Acceleration at the limit [m/s^2].
        loads_at_limit: Tire normal loads while the limit force is applied [N].
        torque_caps_nm: Engine torque that puts the limit force on the ground, per forward
            gear, first gear first [N m].
    """

    limit: TractionLimit
    max_accel_mps2: float
    loads_at_limit: WheelLoads
    torque_caps_nm: tuple[float, ...]


def steady_state_limits(model: VehicleModel, *, friction_coefficient: float | None = None,
                        speed_mps: float = 0.0) -> SteadyStateLimits:
    """Forward traction limit, acceleration, loads and per-gear torque caps at ``speed_mps``."""
    limit = traction_limit(model, friction_coefficient=friction_coefficient, direction=1,
                           speed_mps=speed_mps)
    count = model.params.drivetrain.gear_count
    caps = tuple(torque_cap_nm(model, model.gear(gear), limit, speed_mps=speed_mps)
                 for gear in range(1, count + 1))
    return SteadyStateLimits(
        limit=limit,
        max_accel_mps2=accel_mps2(model, limit.force_n, direction=1, speed_mps=speed_mps),
        loads_at_limit=wheel_loads(model, limit.force_n, direction=1, speed_mps=speed_mps),
        torque_caps_nm=caps,
    )
