"""Drive force at the ground and the acceleration it gives (eq 2-9 with the equation of motion).

While the tires grip, part of the engine torque spins up the rotating parts and the rest reaches
the ground; the net force accelerates the vehicle's translating mass.
"""

from __future__ import annotations

from tract_estimator.core.driveline import GearModel, ideal_tractive_force_n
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
