"""Drive force from engine torque, traction margin and the torque cap (eq 2-9 inverted).

The cap is the transmission-input torque that puts exactly the traction-limited force on the
ground in a given gear, including the torque that accelerates the rotating parts while the
vehicle accelerates at the limit, ``a_x = (F_xmax - R) / (M + M_nd)`` (eq 2-20 with road load).
"""

from __future__ import annotations

import math

from tract_estimator.core.driveline import (
    GearModel,
    engine_torque_for_force_nm,
    ideal_tractive_force_n,
)
from tract_estimator.core.limits import TractionLimit
from tract_estimator.core.model import VehicleModel


def drive_force_n(model: VehicleModel, engine_torque_nm: float, gear: GearModel, *,
                  direction: int = 1, speed_mps: float = 0.0) -> float:
    """Ground force the torque puts on the road in ``gear`` while the tires grip [N].

    Solves eq 2-9 together with the vehicle's equation of motion
    ``(M + M_nd) a_x = F_x - R``: part of the engine torque accelerates the rotating parts,
    the rest reaches the ground. ``direction`` is the direction of travel that road load
    ``R`` opposes; ``speed_mps`` the speed magnitude for drag. 0 in neutral.
    """
    if gear.overall_ratio == 0.0:
        return 0.0
    inertia_share = gear.rotating_mass_kg / model.translating_mass_kg
    ideal = ideal_tractive_force_n(engine_torque_nm, gear, model.tire_radius_m)
    road_load = model.road_load_n(direction, speed_mps)
    return (ideal + inertia_share * road_load) / (1.0 + inertia_share)


def accel_mps2(model: VehicleModel, ground_force_n: float, *, direction: int = 1,
               speed_mps: float = 0.0) -> float:
    """Longitudinal acceleration a net ground force produces, ``(F - R) / (M + M_nd)``."""
    return (ground_force_n - model.road_load_n(direction, speed_mps)) / model.translating_mass_kg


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
