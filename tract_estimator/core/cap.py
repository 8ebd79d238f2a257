"""The torque cap (eq 2-9 inverted) and the traction margin.

The cap is the transmission-input torque that puts exactly the traction-limited force on the
ground in a given gear, including the torque that accelerates the rotating parts while the
vehicle accelerates at the limit, ``a_x = (F_xmax - R) / (M + M_nd)`` (eq 2-20 with road load).
"""

from __future__ import annotations

import math

from tract_estimator.core.drive import accel_mps2
from tract_estimator.core.driveline import GearModel, engine_torque_for_force_nm
from tract_estimator.core.limits import TractionLimit
from tract_estimator.core.model import VehicleModel


def torque_cap_nm(model: VehicleModel, gear: GearModel, limit: TractionLimit, *,
                  speed_mps: float = 0.0, travel: int | None = None) -> float:
    """Largest engine torque [N m] that keeps the driven wheels within ``limit`` in ``gear``.

    ``T = r (F_xmax + M_r a_x) / (N_tf eta_tf)`` with ``a_x`` the acceleration at the limit
    (eq 2-9 inverted). ``limit`` must be the limit in the gear's direction; ``travel`` is the
    direction of motion road load opposes (the gear's when None). In neutral no torque reaches
    the wheels, so the cap is ``inf``.
    """
    if gear.overall_ratio == 0.0:
        return math.inf
    accel = accel_mps2(model, limit.force_n,
                       direction=gear.direction if travel is None else travel,
                       speed_mps=speed_mps)
    return engine_torque_for_force_nm(limit.force_n, gear, model.tire_radius_m, accel)


def traction_margin(drive_force_n: float, limit_force_n: float) -> float:
    """``1 - F_x / F_xmax``: 1 with no drive force, 0 at the limit, negative beyond it."""
    if limit_force_n == 0.0:
        return 1.0 if drive_force_n == 0.0 else -math.inf
    return 1.0 - drive_force_n / limit_force_n
