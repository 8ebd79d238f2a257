"""Driveline kinematics and tractive effort (Gillespie ch. 2, eqs 2-8a and 2-9).

Gear indices follow ``GearState.msg``: 1..N forward, 0 neutral, -1 reverse. Overall ratios are
signed: a reverse gear has a negative ratio, so a positive engine torque drives backwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.errors import OperatingPointError
from tract_estimator.core.params import DrivetrainParams, VehicleParams

NEUTRAL: Final = 0
REVERSE: Final = -1


@dataclass(frozen=True, slots=True)
class GearModel:
    """What one gear does to torque, speed and inertia.

    Attributes:
        gear: Gear index (1..N forward, 0 neutral, -1 reverse).
        overall_ratio: Signed N_tf = N_t N_f; 0 in neutral, negative in reverse.
        efficiency: Combined transmission and final-drive efficiency eta_tf.
        rotating_mass_kg: Effective mass M_r of the rotating parts reflected to the
            ground in this gear, ``[(I_e + I_t) N_tf^2 + I_d N_f^2 + I_w] / r^2`` [kg]
            (Gillespie eq 2-9); 0 in neutral, where the engine is decoupled.
        driveline_inertia_kgm2: Inertia of the engine, transmission and driveshaft as the
            driven wheels feel it together, ``J = (I_e + I_t) N_tf^2 + I_d N_f^2``
            [kg m^2]; it turns at the driven wheels' mean speed (weighted by their shares of
            the drive). 0 in neutral.
    """

    gear: int
    overall_ratio: float
    efficiency: float
    rotating_mass_kg: float
    driveline_inertia_kgm2: float = 0.0

    @property
    def direction(self) -> int:
        """+1 when positive torque drives forward, -1 in reverse, 0 in neutral."""
        if self.overall_ratio > 0.0:
            return 1
        if self.overall_ratio < 0.0:
            return -1
        return 0


def unknown_gear_message(gear: int, gear_count: int) -> str:
    """The problem line for a gear index a drivetrain with ``gear_count`` gears does not have."""
    return f'gear = {gear}: must be -1 (reverse), 0 (neutral) or 1..{gear_count}'


def driven_wheel_count(drivetrain: DrivetrainParams) -> int:
    """Number of wheels turning with the driveline: 2 per axle with a share of the drive.

    An AWD car whose centre split sends nothing to one axle drives two wheels, like the
    two-wheel-drive car it then is.
    """
    share = drivetrain.effective_front_torque_fraction
    return 2 * ((share > 0.0) + (share < 1.0))


def rotating_mass_kg(vehicle: VehicleParams, drivetrain: DrivetrainParams,
                     overall_ratio: float) -> float:
    """Effective mass of the driveline's rotating parts at the ground [kg] (eq 2-9).

    ``[(I_e + I_t) N_tf^2 + I_d N_f^2 + I_w] / r^2`` with I_w the inertia of all driven
    wheels and their axle shafts.
    """
    wheels = driven_wheel_count(drivetrain) * vehicle.wheel_inertia_kgm2
    bracket = driveline_inertia_kgm2(drivetrain, overall_ratio) + wheels
    return bracket / vehicle.tire_radius_m**2


def driveline_inertia_kgm2(drivetrain: DrivetrainParams, overall_ratio: float) -> float:
    """``(I_e + I_t) N_tf^2 + I_d N_f^2`` [kg m^2]: the engine side felt at the wheels (eq 2-9)."""
    return (drivetrain.engine_inertia_kgm2 * overall_ratio**2
            + drivetrain.driveshaft_inertia_kgm2 * drivetrain.final_drive_ratio**2)


def gear_model(vehicle: VehicleParams, drivetrain: DrivetrainParams, gear: int) -> GearModel:
    """The :class:`GearModel` of one gear index; raises OperatingPointError if it is unknown."""
    final = drivetrain.final_drive_ratio
    if gear == NEUTRAL:
        return GearModel(gear=gear, overall_ratio=0.0, efficiency=1.0, rotating_mass_kg=0.0)
    if gear == REVERSE:
        ratio = -drivetrain.reverse_ratio * final
        efficiency = drivetrain.reverse_efficiency
    elif 1 <= gear <= drivetrain.gear_count:
        ratio = drivetrain.gear_ratios[gear - 1] * final
        efficiency = drivetrain.gear_efficiencies[gear - 1]
    else:
        raise OperatingPointError(unknown_gear_message(gear, drivetrain.gear_count))
    return GearModel(gear=gear, overall_ratio=ratio, efficiency=efficiency,
                     rotating_mass_kg=rotating_mass_kg(vehicle, drivetrain, ratio),
                     driveline_inertia_kgm2=driveline_inertia_kgm2(drivetrain, ratio))


def wheel_speed_radps(engine_speed_radps: float, overall_ratio: float) -> float:
    """Wheel speed omega_w = omega_e / (N_t N_f) [rad/s] (eq 2-8a); needs a gear engaged."""
    return engine_speed_radps / overall_ratio


def wheel_torque_nm(engine_torque_nm: float, gear: GearModel) -> float:
    """Torque the driveline delivers to the driven wheels together [N m].

    ``T_e N_tf eta_tf`` while the engine drives (eq 2-9); while the wheels drive the engine
    (engine braking, ``T_e < 0``) power flows the other way and the losses with it, so
    ``T_e N_tf / eta_tf``.
    """
    if engine_torque_nm >= 0.0:
        return gear.efficiency * gear.overall_ratio * engine_torque_nm
    return gear.overall_ratio * engine_torque_nm / gear.efficiency


def ideal_tractive_force_n(engine_torque_nm: float, gear: GearModel,
                           tire_radius_m: float) -> float:
    """Tractive force with inertial losses neglected, T_e N_tf eta_tf / r [N] (eq 2-9).

    Engine braking divides by the efficiency instead (see :func:`wheel_torque_nm`).
    """
    return wheel_torque_nm(engine_torque_nm, gear) / tire_radius_m


def engine_torque_for_force_nm(force_n: float, gear: GearModel, tire_radius_m: float,
                               accel_mps2: float) -> float:
    """Engine torque that puts ``force_n`` on the ground while accelerating at ``accel_mps2``.

    Eq 2-9 solved for T_e: ``T_e = r (F_x + M_r a_x) / (N_tf eta_tf)`` [N m], or
    ``r (F_x + M_r a_x) eta_tf / N_tf`` when that torque brakes (the inverse of
    :func:`wheel_torque_nm`). Needs a gear.
    """
    wheel = tire_radius_m * (force_n + gear.rotating_mass_kg * accel_mps2)
    driving = wheel / (gear.overall_ratio * gear.efficiency)
    return driving if driving >= 0.0 else wheel * gear.efficiency / gear.overall_ratio


register_pickling(globals())
