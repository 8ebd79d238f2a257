"""One evaluation of the whole model at an operating point: what the node publishes.

This is the single function the node, offline replay and the prototyping loop call per
wheel-speed sample. It is pure: the caller supplies the latest torque, gear and wheel speeds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.cap import torque_cap_nm, traction_margin
from tract_estimator.core.drive import accel_mps2, drive_force_n
from tract_estimator.core.driveline import GearModel
from tract_estimator.core.errors import OperatingPointError
from tract_estimator.core.limits import TractionLimit, traction_limit
from tract_estimator.core.loads import WheelLoads, wheel_loads
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.slip import DEFAULT_SLIP_SPEED_FLOOR_MPS, slip_ratios, vehicle_speed_mps

STANDSTILL_SPEED_MPS: Final = 0.05
"""Below this speed the direction of travel is taken from the gear, not the wheels."""


@dataclass(slots=True)
class Estimate:
    """The estimator's answer at one operating point.

    Attributes:
        speed_mps: Vehicle speed estimate [m/s], signed.
        drive_force_n: Ground force the torque and gear put on the road if the tires grip [N].
        transmitted_force_n: The ground force used for load transfer [N]: the drive force
            capped at the traction limit, or the observed force while the driven wheels are
            past their tires' peak.
        accel_mps2: Longitudinal acceleration used for load transfer [m/s^2]:
            ``(transmitted force - road load) / (M + M_nd)``.
        limit: The traction limit in the direction of the drive force: the engaged gear's,
            or the opposite one while the engine brakes.
        margin: ``1 - drive_force_n / limit.force_n``.
        torque_cap_nm: Largest engine torque within the limit in the engaged gear [N m];
            ``inf`` in neutral.
        cap_active: True when the engine torque exceeds the cap.
        loads: Tire normal loads [N].
        slip_ratio: Slip of each wheel, front_left, front_right, rear_left, rear_right.
    """

    speed_mps: Final[float]
    drive_force_n: Final[float]
    transmitted_force_n: Final[float]
    accel_mps2: Final[float]
    limit: Final[TractionLimit]
    margin: Final[float]
    torque_cap_nm: Final[float]
    cap_active: Final[bool]
    loads: Final[WheelLoads]
    slip_ratio: Final[tuple[float, float, float, float]]

    def __init__(self, speed_mps: float, drive_force_n: float, transmitted_force_n: float,
                 accel_mps2: float, limit: TractionLimit, margin: float, torque_cap_nm: float,
                 cap_active: bool, loads: WheelLoads,
                 slip_ratio: tuple[float, float, float, float]) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.speed_mps = speed_mps
        self.drive_force_n = drive_force_n
        self.transmitted_force_n = transmitted_force_n
        self.accel_mps2 = accel_mps2
        self.limit = limit
        self.margin = margin
        self.torque_cap_nm = torque_cap_nm
        self.cap_active = cap_active
        self.loads = loads
        self.slip_ratio = slip_ratio


@dataclass(slots=True)
class Kinematics:
    """What the wheel speeds and the gear say before any force is computed.

    Attributes:
        gear: The engaged gear's model.
        speed_mps: Vehicle speed estimate [m/s], signed.
        travel: Direction of travel that road load opposes: +1 or -1 (the gear's at
            standstill, forward in neutral).
        slip_ratio: Slip of each wheel, front_left, front_right, rear_left, rear_right.
    """

    gear: Final[GearModel]
    speed_mps: Final[float]
    travel: Final[int]
    slip_ratio: Final[tuple[float, float, float, float]]

    def __init__(self, gear: GearModel, speed_mps: float, travel: int,
                 slip_ratio: tuple[float, float, float, float]) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.gear = gear
        self.speed_mps = speed_mps
        self.travel = travel
        self.slip_ratio = slip_ratio


def kinematics(model: VehicleModel, *, engine_torque_nm: float, gear: int,
               wheel_speeds_radps: tuple[float, float, float, float],
               slip_speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS) -> Kinematics:
    """Gear, speed, direction of travel and slip at one operating point.

    The engine brakes when its torque is negative with a gear engaged (power flows from the
    wheels to the engine, in reverse as in a forward gear); an AWD car then takes its fastest
    wheel as the speed reference, otherwise its slowest.

    Raises:
        OperatingPointError: An unknown gear, or a slip speed floor that is not positive.
    """
    if not slip_speed_floor_mps > 0.0:
        raise OperatingPointError(
            f'slip_speed_floor_mps = {slip_speed_floor_mps!r}: must be a number > 0')
    gear_state = model.gear(gear)
    radius = model.tire_radius_m
    engine_braking = gear_state.direction != 0 and engine_torque_nm < 0.0
    speed = vehicle_speed_mps(model.layout, wheel_speeds_radps, radius,
                              engine_braking=engine_braking)
    if abs(speed) >= STANDSTILL_SPEED_MPS:
        travel = 1 if speed > 0.0 else -1
    else:
        travel = gear_state.direction or 1
    return Kinematics(gear=gear_state, speed_mps=speed, travel=travel,
                      slip_ratio=slip_ratios(wheel_speeds_radps, radius, speed,
                                             speed_floor_mps=slip_speed_floor_mps))


def evaluate(model: VehicleModel, *, engine_torque_nm: float, gear: int,
             wheel_speeds_radps: tuple[float, float, float, float],
             friction_coefficient: float | None = None,
             slip_speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS,
             state: Kinematics | None = None,
             observed_force_n: float | None = None) -> Estimate:
    """Evaluate loads, limit, margin, cap and slip at one operating point.

    Args:
        model: The vehicle.
        engine_torque_nm: Transmission-input torque [N m].
        gear: Gear index (1..N, 0 neutral, -1 reverse); OperatingPointError if unknown.
        wheel_speeds_radps: Wheel speeds [rad/s], front_left, front_right, rear_left,
            rear_right.
        friction_coefficient: Peak mu; the model's road value when None.
        slip_speed_floor_mps: Lowest speed used as the slip denominator [m/s], > 0.
        state: The :func:`kinematics` of these inputs, when the caller has them already.
        observed_force_n: The driven wheels' observed ground force [N], given while they
            are past their tires' peak: the loads follow it instead of the drive force
            capped at the limit, and the margin is at most 0 whatever the torque says.

    Raises:
        OperatingPointError: An unknown gear, a friction coefficient outside (0, 2], or a
            slip speed floor that is not positive.
    """
    if state is None:
        state = kinematics(model, engine_torque_nm=engine_torque_nm, gear=gear,
                           wheel_speeds_radps=wheel_speeds_radps,
                           slip_speed_floor_mps=slip_speed_floor_mps)
    gear_state, speed, travel = state.gear, state.speed_mps, state.travel
    magnitude = abs(speed)
    force = drive_force_n(model, engine_torque_nm, gear_state, direction=travel,
                          speed_mps=magnitude)
    gear_limit = traction_limit(model, friction_coefficient=friction_coefficient,
                                direction=gear_state.direction, speed_mps=magnitude,
                                travel=travel)
    # Engine braking pushes the other way: the tires hold it up to the limit in that direction.
    limit = gear_limit
    if gear_state.direction * force < 0.0:
        limit = traction_limit(model, friction_coefficient=friction_coefficient,
                               direction=-gear_state.direction, speed_mps=magnitude,
                               travel=travel)
    margin = traction_margin(force, limit.force_n)
    if observed_force_n is not None:
        transmitted = observed_force_n
        margin = min(margin, 0.0)
    elif limit.direction * force > limit.direction * limit.force_n:
        transmitted = limit.force_n
    else:
        transmitted = force
    cap = torque_cap_nm(model, gear_state, gear_limit, speed_mps=magnitude, travel=travel)
    return Estimate(
        speed_mps=speed,
        drive_force_n=force,
        transmitted_force_n=transmitted,
        accel_mps2=accel_mps2(model, transmitted, direction=travel, speed_mps=magnitude),
        limit=limit,
        margin=margin,
        torque_cap_nm=cap,
        cap_active=engine_torque_nm > cap,
        loads=wheel_loads(model, transmitted, direction=travel, speed_mps=magnitude),
        slip_ratio=state.slip_ratio,
    )


register_pickling(globals())
