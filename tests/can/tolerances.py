"""How far the estimator's outputs may move when its inputs are quantised by a DBC.

A signal of scale ``q`` carries its value to within ``q / 2`` (cantools rounds to the nearest
raw code). The outputs are smooth functions of the inputs except at a few kinks (the traction
limit capping the transmitted force, the slip speed floor), so the change an output may show is
bounded, to first order, by the sum over the inputs of the change one input's worst error
makes on its own. Each term is evaluated with the core at the native inputs, both ways
(``x + d`` and ``x - d``, taking the larger), and the sum doubled for curvature and for kinks
within ``d``; a tiny floor covers float rounding where an output does not depend on the inputs
at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tract_estimator.core.estimate import Estimate, evaluate
from tract_estimator.core.model import VehicleModel

SAFETY_FACTOR = 2.0
FLOAT_FLOOR = 1e-9

OUTPUT_FIELDS = ('drive_force_n', 'traction_limit_n', 'margin', 'speed_mps', 'accel_mps2',
                 'slip_fl', 'slip_fr', 'slip_rl', 'slip_rr', 'load_fl', 'load_fr', 'load_rl',
                 'load_rr', 'torque_cap_nm')
"""The outputs compared, named after the message fields they are published in."""


def output_values(estimate: Estimate) -> dict[str, float]:
    """The compared outputs of one estimate, by :data:`OUTPUT_FIELDS` name."""
    loads = estimate.loads
    slip = estimate.slip_ratio
    return {
        'drive_force_n': estimate.drive_force_n, 'traction_limit_n': estimate.limit.force_n,
        'margin': estimate.margin, 'speed_mps': estimate.speed_mps,
        'accel_mps2': estimate.accel_mps2, 'slip_fl': slip[0], 'slip_fr': slip[1],
        'slip_rl': slip[2], 'slip_rr': slip[3], 'load_fl': loads.front_left_n,
        'load_fr': loads.front_right_n, 'load_rl': loads.rear_left_n,
        'load_rr': loads.rear_right_n, 'torque_cap_nm': estimate.torque_cap_nm,
    }


@dataclass(frozen=True, slots=True)
class Resolution:
    """Worst quantisation error of each input: half the signal's scale, in SI units."""

    torque_nm: float
    wheel_speed_radps: float


def _difference(first: float, second: float) -> float:
    if math.isinf(first) or math.isinf(second):
        return 0.0 if first == second else math.inf
    return abs(first - second)


def tolerances(model: VehicleModel, *, torque_nm: float, gear: int,
               wheel_speeds_radps: tuple[float, float, float, float], resolution: Resolution,
               slip_speed_floor_mps: float) -> dict[str, float]:
    """The tolerance of each output at one operating point, by :data:`OUTPUT_FIELDS` name."""
    def outputs(torque: float, speeds: tuple[float, float, float, float]) -> dict[str, float]:
        return output_values(evaluate(model, engine_torque_nm=torque, gear=gear,
                                      wheel_speeds_radps=speeds,
                                      slip_speed_floor_mps=slip_speed_floor_mps))

    base = outputs(torque_nm, wheel_speeds_radps)
    perturbed: list[tuple[dict[str, float], dict[str, float]]] = [
        (outputs(torque_nm + resolution.torque_nm, wheel_speeds_radps),
         outputs(torque_nm - resolution.torque_nm, wheel_speeds_radps))]
    for wheel in range(4):
        up = list(wheel_speeds_radps)
        down = list(wheel_speeds_radps)
        up[wheel] += resolution.wheel_speed_radps
        down[wheel] -= resolution.wheel_speed_radps
        perturbed.append((outputs(torque_nm, (up[0], up[1], up[2], up[3])),
                          outputs(torque_nm, (down[0], down[1], down[2], down[3]))))
    result: dict[str, float] = {}
    for name in OUTPUT_FIELDS:
        spread = sum(max(_difference(plus[name], base[name]),
                         _difference(minus[name], base[name])) for plus, minus in perturbed)
        scale = abs(base[name]) if math.isfinite(base[name]) else 1.0
        result[name] = SAFETY_FACTOR * spread + FLOAT_FLOOR * max(1.0, scale)
    return result
