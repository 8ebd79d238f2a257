"""Traction-limited drive force in closed form (Gillespie eqs 2-13, 2-20 .. 2-26).

Every load the driven wheels carry is affine in the total drive force F (longitudinal transfer
through ``a_x``, transverse shift through the drive torque), so each friction constraint
``axle force <= mu * load`` is linear in F and solves directly: no iteration, no lag behind
the operating point. The limit is the smallest of:

* per driven axle, the axle's total friction, ``s_i F <= mu W_i`` (locked differential,
  eqs 2-24, 2-26);
* per driven axle with an open or limited-slip differential, the torque the light wheel can
  react, ``s_i F <= mu (1 + TBR) W_light`` (TBR = 1: open, eqs 2-23, 2-25);
* per axle, wheel lift: no tire load may fall below zero.

``s_i`` is the axle's share of the drive force (the centre torque split for AWD).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.errors import OperatingPointError
from tract_estimator.core.model import AxleModel, VehicleModel
from tract_estimator.core.params import MAX_FRICTION_COEFFICIENT

_MAX_FRICTION_COEFFICIENT: Final = MAX_FRICTION_COEFFICIENT
"""A constant of the compiled module (core.params is plain Python)."""


class LimitReason(StrEnum):
    """Which kind of constraint sets the traction limit."""

    AXLE_FRICTION = 'axle_friction'
    """Both wheels of an axle at mu times their load (locked, or equal wheel loads)."""
    WHEEL_FRICTION = 'wheel_friction'
    """The lighter wheel at mu times its load, the differential unable to bias more torque."""
    WHEEL_LIFT = 'wheel_lift'
    """A wheel would leave the ground before friction runs out."""


@dataclass(slots=True)
class TractionLimit:
    """The largest drive force the tires can transmit in one direction.

    Attributes:
        force_n: Signed limit force at the ground [N]: positive forward, negative in
            reverse; 0 when no wheel is driven (neutral).
        direction: +1 forward, -1 reverse, 0 neutral.
        friction_coefficient: The mu it was computed for.
        limited_by: Name of the wheel (``rear_right``) or axle (``rear``) that limits it.
        reason: The kind of constraint that binds.
    """

    force_n: Final[float]
    direction: Final[int]
    friction_coefficient: Final[float]
    limited_by: Final[str]
    reason: Final[LimitReason]

    def __init__(self, force_n: float, direction: int, friction_coefficient: float,
                 limited_by: str, reason: LimitReason) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.force_n = force_n
        self.direction = direction
        self.friction_coefficient = friction_coefficient
        self.limited_by = limited_by
        self.reason = reason


def _axle_loads_affine(model: VehicleModel, direction: int, travel: int,
                       speed_mps: float) -> tuple[float, float, float]:
    """Front axle load as ``A_f + B_f u`` in the force magnitude u = |F|: (A_f, B_f, A_r).

    ``direction`` is the force's, ``travel`` the direction of motion that road load opposes.
    """
    pitch_offset = model.pitch_offset_n(travel, speed_mps)
    static_front = (model.weight_normal_n * model.cg_to_rear_axle_m
                    - model.cg_height_m * pitch_offset) / model.wheelbase_m
    slope_front = -model.cg_height_m * model.pitch_slope * direction / model.wheelbase_m
    return static_front, slope_front, model.weight_normal_n - static_front


_SIDES: Final = {'front': ('front_left', 'front_right'), 'rear': ('rear_left', 'rear_right')}
"""The wheels of each axle, left and right: the names :func:`_light_wheel` gives, made once."""


def _light_wheel(axle: AxleModel, direction: int) -> str:
    sense = axle.lateral_shift_per_n * direction
    if sense > 0.0 or sense < 0.0:
        sides = _SIDES.get(axle.name)
        if sides is not None:
            return sides[1] if sense > 0.0 else sides[0]
        return f'{axle.name}_right' if sense > 0.0 else f'{axle.name}_left'
    return axle.name


def _bound(numerator: float, denominator: float) -> float:
    """Largest u with ``denominator * u <= numerator``; inf when the constraint never binds."""
    if numerator <= 0.0:
        return 0.0
    if denominator <= 0.0:
        return math.inf
    return numerator / denominator


def check_friction_coefficient(friction_coefficient: float) -> None:
    """Raise OperatingPointError unless mu is in (0, MAX_FRICTION_COEFFICIENT]."""
    if not 0.0 < friction_coefficient <= _MAX_FRICTION_COEFFICIENT:  # also refuses NaN
        raise OperatingPointError(f'friction_coefficient = {friction_coefficient!r}: must be '
                                  f'in (0, {MAX_FRICTION_COEFFICIENT:g}]')


def _axle_bound(axle: AxleModel, static: float, slope: float, mu: float, best: float,
                binding: AxleModel | None, reason: LimitReason,
                ) -> tuple[float, AxleModel | None, LimitReason]:
    """The lowest of ``best`` and ``axle``'s bounds, with the axle and reason that set it."""
    shift = abs(axle.lateral_shift_per_n)
    lift = _bound(0.5 * static, shift - 0.5 * slope)
    if lift < best:
        best, binding, reason = lift, axle, LimitReason.WHEEL_LIFT
    share = axle.drive_share
    if share <= 0.0:
        return best, binding, reason
    total = _bound(mu * static, share - mu * slope)
    if total < best:
        best, binding, reason = total, axle, LimitReason.AXLE_FRICTION
    if axle.bias_ratio != math.inf:
        grip = mu * (1.0 + axle.bias_ratio)
        biased = _bound(grip * 0.5 * static, share - grip * (0.5 * slope - shift))
        if biased < best:
            best, binding, reason = biased, axle, LimitReason.WHEEL_FRICTION
    return best, binding, reason


def traction_limit(model: VehicleModel, *, friction_coefficient: float | None = None,
                   direction: int = 1, speed_mps: float = 0.0,
                   travel: int | None = None) -> TractionLimit:
    """The traction-limited force [N] of the vehicle in ``direction``.

    Args:
        model: The vehicle.
        friction_coefficient: Peak tire-road mu; the model's road value when None.
            OperatingPointError outside (0, 2].
        direction: Direction of the force: +1 forward (drive in a forward gear, engine braking
            in reverse), -1 backward, 0 for neutral (limit 0).
        speed_mps: Speed magnitude, for drag (which shifts load through its moment).
        travel: Direction of motion that rolling resistance and drag oppose; ``direction``
            when None (a launch).

    Returns:
        The limit, with the wheel or axle that sets it.
    """
    mu = model.friction_coefficient if friction_coefficient is None else friction_coefficient
    check_friction_coefficient(mu)
    if direction == 0:
        return TractionLimit(force_n=0.0, direction=0, friction_coefficient=mu,
                             limited_by='none', reason=LimitReason.AXLE_FRICTION)
    static_front, slope_front, static_rear = _axle_loads_affine(
        model, direction, direction if travel is None else travel, speed_mps)
    # The binding constraint as (axle, reason); its name is formatted once, at the end. One
    # call per axle, front first (a loop over a tuple of them would box each load).
    best, axle, reason = _axle_bound(model.front, static_front, slope_front, mu, math.inf,
                                     None, LimitReason.WHEEL_LIFT)
    best, axle, reason = _axle_bound(model.rear, static_rear, -slope_front, mu, best, axle,
                                     reason)
    # The unloading axle's lift bound is always finite, so some constraint binds.
    assert axle is not None
    limited_by = axle.name if reason is LimitReason.AXLE_FRICTION else _light_wheel(axle,
                                                                                    direction)
    return TractionLimit(force_n=direction * best, direction=direction,
                         friction_coefficient=mu, limited_by=limited_by, reason=reason)


register_pickling(globals())
