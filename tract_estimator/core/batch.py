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
from tract_estimator.core.limits import check_friction_coefficient
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import MAX_FRICTION_COEFFICIENT, Layout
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


def _vehicle_speed(layout: Layout, speeds: FloatArray, radius: float,
                   engine_braking: npt.NDArray[np.bool_]) -> FloatArray:
    if layout is Layout.RWD:
        return 0.5 * (speeds[:, 0] + speeds[:, 1]) * radius
    if layout is Layout.FWD:
        return 0.5 * (speeds[:, 2] + speeds[:, 3]) * radius
    magnitudes = np.abs(speeds)
    least_slip = np.where(engine_braking, np.argmax(magnitudes, axis=1),
                          np.argmin(magnitudes, axis=1))
    return np.asarray(speeds[np.arange(speeds.shape[0]), least_slip] * radius,
                      dtype=np.float64)


def evaluate_batch(model: VehicleModel, *, engine_torque_nm: npt.ArrayLike,
                   gear: npt.ArrayLike, wheel_speeds_radps: npt.ArrayLike,
                   friction_coefficient: npt.ArrayLike | None = None,
                   slip_speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS) -> BatchEstimate:
    """Evaluate the estimate at n operating points.

    Args:
        model: The vehicle.
        engine_torque_nm: Torques [N m], shape (n,).
        gear: Gear indices, (n,); OperatingPointError names the first unknown one.
            Non-integer values are refused, not truncated.
        wheel_speeds_radps: Wheel speeds [rad/s], (n, 4).
        friction_coefficient: mu per point (n,) or one value; the model's road value if None;
            each in (0, 2].
        slip_speed_floor_mps: Lowest speed used as the slip denominator [m/s], > 0.

    Raises:
        OperatingPointError: Shapes that do not match, an unknown or non-integer gear, mu out
            of range or a non-positive slip floor, naming the first offending value.
    """
    torque = np.asarray(engine_torque_nm, dtype=np.float64)
    requested_gears = np.asarray(gear)
    gears = requested_gears.astype(np.int64)
    if np.any(gears != requested_gears):
        bad = requested_gears[gears != requested_gears][0]
        raise OperatingPointError(f'gear = {bad.item()!r}: must be a whole number')
    speeds = np.asarray(wheel_speeds_radps, dtype=np.float64).reshape(-1, 4)
    if not torque.shape == gears.shape == (speeds.shape[0],):
        raise OperatingPointError(
            f'engine_torque_nm {torque.shape}, gear {gears.shape} and wheel_speeds_radps '
            f'{speeds.shape}: must be (n,), (n,) and (n, 4)')
    mu = np.broadcast_to(np.asarray(
        model.friction_coefficient if friction_coefficient is None else friction_coefficient,
        dtype=np.float64), torque.shape)
    out_of_range = ~((mu > 0.0) & (mu <= MAX_FRICTION_COEFFICIENT))
    if np.any(out_of_range):
        check_friction_coefficient(float(mu[out_of_range][0]))
    if not slip_speed_floor_mps > 0.0:
        raise OperatingPointError(
            f'slip_speed_floor_mps = {slip_speed_floor_mps!r}: must be a number > 0')
    ratio, efficiency, rotating = _gear_tables(model, gears)
    gear_direction = np.sign(ratio)
    radius, mass_t = model.tire_radius_m, model.translating_mass_kg

    speed = _vehicle_speed(model.params.drivetrain.layout, speeds, radius,
                           (gear_direction != 0.0) & (torque < 0.0))
    magnitude = np.abs(speed)
    travel = np.where(magnitude >= STANDSTILL_SPEED_MPS, np.sign(speed),
                      np.where(gear_direction != 0.0, gear_direction, 1.0))
    resistive = model.rolling_resistance_n + model.drag_n_per_mps2 * magnitude**2
    # Road load and the longitudinal force at CG height with no drive (see VehicleModel).
    road_load = travel * resistive + model.weight_grade_n
    pitch_offset = (-model.pitch_slope * road_load + model.weight_grade_n
                    + travel * model.drag_n_per_mps2 * magnitude**2)

    # Drive force: eq 2-9 with the equation of motion (see cap.drive_force_n).
    share = rotating / mass_t
    # Losses against the flow of power: divided by eta_tf while the engine brakes.
    ideal = np.where(torque >= 0.0, efficiency * ratio * torque,
                     ratio * torque / efficiency) / radius
    force = np.where(ratio == 0.0, 0.0, (ideal + share * road_load) / (1.0 + share))

    def limit_in(direction: FloatArray) -> FloatArray:
        """The signed traction limit in ``direction`` (see limits.traction_limit)."""
        static_front = (model.weight_normal_n * model.cg_to_rear_axle_m
                        - model.cg_height_m * pitch_offset) / model.wheelbase_m
        slope_front = -model.cg_height_m * model.pitch_slope * direction / model.wheelbase_m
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
        return np.asarray(np.where(direction == 0.0, 0.0, direction * best), dtype=np.float64)

    gear_limit = limit_in(gear_direction)
    # Engine braking pushes the other way: the tires hold it up to the limit in that direction.
    braking = gear_direction * force < 0.0
    limit = np.where(braking, limit_in(-gear_direction), gear_limit) if np.any(braking) else (
        gear_limit)
    limit_direction = np.where(braking, -gear_direction, gear_direction)

    transmitted = np.where(limit_direction * force > limit_direction * limit, limit, force)
    accel = (transmitted - road_load) / mass_t
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        accel_limit = (gear_limit - road_load) / mass_t
        cap_wheel = radius * (gear_limit + rotating * accel_limit)
        cap = cap_wheel / (ratio * efficiency)
        cap = np.where(cap >= 0.0, cap, cap_wheel * efficiency / ratio)  # a braking cap
        margin = 1.0 - force / limit
    cap = np.where(ratio == 0.0, np.inf, cap)
    margin = np.where(limit == 0.0, np.where(force == 0.0, 1.0, -np.inf), margin)

    # Loads at the transmitted force (see loads.wheel_loads).
    pitch = model.pitch_slope * transmitted + pitch_offset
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
