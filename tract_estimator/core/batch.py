"""The estimate over arrays of operating points, for bag analysis (numpy).

Same equations and conventions as :func:`tract_estimator.core.estimate.evaluate`, evaluated
for many points at once; the two agree to 1e-9 (tested). Use the scalar path per message and
this one for whole recordings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tract_estimator.core.driveline import unknown_gear_message
from tract_estimator.core.errors import OperatingPointError
from tract_estimator.core.estimate import STANDSTILL_SPEED_MPS
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import Layout
from tract_estimator.core.slip import DEFAULT_SLIP_SPEED_FLOOR_MPS

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class BatchEstimate:
    """Arrays of the :class:`tract_estimator.core.estimate.Estimate` fields, one row a point.

    Attributes:
        speed_mps: Vehicle speed estimate [m/s], shape (n,).
        drive_force_n: Ground force of the torque and gear [N], (n,).
        transmitted_force_n: Drive force capped at the limit [N], (n,).
        accel_mps2: Acceleration used for load transfer [m/s^2], (n,).
        limit_force_n: Signed traction limit in the gear's direction [N], (n,).
        margin: ``1 - drive / limit``, (n,).
        torque_cap_nm: Torque cap [N m], inf in neutral, (n,).
        cap_active: Torque above the cap, (n,) bool.
        loads_n: Tire loads [N], (n, 4) in front_left, front_right, rear_left, rear_right order.
        slip_ratio: Wheel slip, (n, 4) in the same order.
    """

    speed_mps: FloatArray
    drive_force_n: FloatArray
    transmitted_force_n: FloatArray
    accel_mps2: FloatArray
    limit_force_n: FloatArray
    margin: FloatArray
    torque_cap_nm: FloatArray
    cap_active: npt.NDArray[np.bool_]
    loads_n: FloatArray
    slip_ratio: FloatArray


def _bound(numerator: FloatArray, denominator: FloatArray) -> FloatArray:
    """Vector form of ``limits._bound``: largest u with ``denominator u <= numerator``."""
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        ratio = numerator / denominator
    return np.where(numerator <= 0.0, 0.0, np.where(denominator <= 0.0, np.inf, ratio))


def _gear_tables(model: VehicleModel,
                 gears: npt.NDArray[np.int64]) -> tuple[FloatArray, FloatArray, FloatArray]:
    known = np.array(sorted(model.gears), dtype=np.int64)
    unknown = np.setdiff1d(np.unique(gears), known)
    if unknown.size:
        raise OperatingPointError(
            unknown_gear_message(int(unknown[0]), model.params.drivetrain.gear_count))
    index = np.searchsorted(known, gears)
    table = [model.gears[int(gear)] for gear in known]
    ratio = np.array([g.overall_ratio for g in table])[index]
    efficiency = np.array([g.efficiency for g in table])[index]
    rotating = np.array([g.rotating_mass_kg for g in table])[index]
    return ratio, efficiency, rotating


def _vehicle_speed(layout: Layout, speeds: FloatArray, radius: float) -> FloatArray:
    if layout is Layout.RWD:
        return 0.5 * (speeds[:, 0] + speeds[:, 1]) * radius
    if layout is Layout.FWD:
        return 0.5 * (speeds[:, 2] + speeds[:, 3]) * radius
    slowest = np.argmin(np.abs(speeds), axis=1)
    return np.asarray(speeds[np.arange(speeds.shape[0]), slowest] * radius, dtype=np.float64)


def evaluate_batch(model: VehicleModel, *, engine_torque_nm: npt.ArrayLike,
                   gear: npt.ArrayLike, wheel_speeds_radps: npt.ArrayLike,
                   friction_coefficient: npt.ArrayLike | None = None,
                   slip_speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS) -> BatchEstimate:
    """Evaluate the estimate at n operating points.

    Args:
        model: The vehicle.
        engine_torque_nm: Torques [N m], shape (n,).
        gear: Gear indices, (n,); OperatingPointError names the first unknown one.
        wheel_speeds_radps: Wheel speeds [rad/s], (n, 4).
        friction_coefficient: mu per point (n,) or one value; the model's road value if None.
        slip_speed_floor_mps: Lowest speed used as the slip denominator [m/s].
    """
    torque = np.asarray(engine_torque_nm, dtype=np.float64)
    gears = np.asarray(gear, dtype=np.int64)
    speeds = np.asarray(wheel_speeds_radps, dtype=np.float64).reshape(-1, 4)
    mu = np.broadcast_to(np.asarray(
        model.friction_coefficient if friction_coefficient is None else friction_coefficient,
        dtype=np.float64), torque.shape)
    ratio, efficiency, rotating = _gear_tables(model, gears)
    gear_direction = np.sign(ratio)
    radius, mass_t = model.tire_radius_m, model.translating_mass_kg

    speed = _vehicle_speed(model.params.drivetrain.layout, speeds, radius)
    magnitude = np.abs(speed)
    travel = np.where(magnitude >= STANDSTILL_SPEED_MPS, np.sign(speed),
                      np.where(gear_direction != 0.0, gear_direction, 1.0))

    def road_load(direction: FloatArray) -> FloatArray:
        resistive = model.rolling_resistance_n + model.drag_n_per_mps2 * magnitude**2
        return np.asarray(direction * resistive + model.weight_grade_n, dtype=np.float64)

    def pitch_offset(direction: FloatArray) -> FloatArray:
        drag = direction * model.drag_n_per_mps2 * magnitude**2
        offset = -model.pitch_slope * road_load(direction) + model.weight_grade_n + drag
        return np.asarray(offset, dtype=np.float64)

    # Drive force: eq 2-9 with the equation of motion (see cap.drive_force_n).
    share = rotating / mass_t
    ideal = torque * ratio * efficiency / radius
    force = np.where(ratio == 0.0, 0.0, (ideal + share * road_load(travel)) / (1.0 + share))

    # Traction limit in the gear's direction (see limits.traction_limit).
    static_front = (model.weight_normal_n * model.cg_to_rear_axle_m
                    - model.cg_height_m * pitch_offset(gear_direction)) / model.wheelbase_m
    slope_front = -model.cg_height_m * model.pitch_slope * gear_direction / model.wheelbase_m
    best = np.full(torque.shape, np.inf)
    for axle, static, slope in ((model.front, static_front, slope_front),
                                (model.rear, model.weight_normal_n - static_front,
                                 -slope_front)):
        shift = abs(axle.lateral_shift_per_n)
        best = np.minimum(best, _bound(0.5 * static, shift - 0.5 * slope))
        if axle.drive_share <= 0.0:
            continue
        best = np.minimum(best, _bound(mu * static, axle.drive_share - mu * slope))
        if np.isfinite(axle.bias_ratio):
            grip = mu * (1.0 + axle.bias_ratio)
            best = np.minimum(best, _bound(grip * 0.5 * static,
                                           axle.drive_share - grip * (0.5 * slope - shift)))
    limit = np.where(gear_direction == 0.0, 0.0, gear_direction * best)

    transmitted = np.where(gear_direction * force > gear_direction * limit, limit, force)
    accel = (transmitted - road_load(travel)) / mass_t
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        accel_limit = (limit - road_load(gear_direction)) / mass_t
        cap = radius * (limit + rotating * accel_limit) / (ratio * efficiency)
        margin = 1.0 - force / limit
    cap = np.where(ratio == 0.0, np.inf, cap)
    margin = np.where(limit == 0.0, np.where(force == 0.0, 1.0, -np.inf), margin)

    # Loads at the transmitted force (see loads.wheel_loads).
    pitch = model.pitch_slope * transmitted + pitch_offset(travel)
    front_axle = (model.weight_normal_n * model.cg_to_rear_axle_m
                  - model.cg_height_m * pitch) / model.wheelbase_m
    rear_axle = model.weight_normal_n - front_axle
    front_shift = model.front.lateral_shift_per_n * transmitted
    rear_shift = model.rear.lateral_shift_per_n * transmitted
    loads = np.stack([0.5 * front_axle + front_shift, 0.5 * front_axle - front_shift,
                      0.5 * rear_axle + rear_shift, 0.5 * rear_axle - rear_shift], axis=1)
    denominator = np.maximum(magnitude, slip_speed_floor_mps)[:, None]
    slip = (speeds * radius - speed[:, None]) / denominator
    return BatchEstimate(speed_mps=speed, drive_force_n=force, transmitted_force_n=transmitted,
                         accel_mps2=accel, limit_force_n=limit, margin=margin,
                         torque_cap_nm=cap, cap_active=torque > cap, loads_n=loads,
                         slip_ratio=slip)
