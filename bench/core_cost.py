"""Core cost: one scalar update (``evaluate``, ``Estimator.on_wheel_speeds``) and the batch path.

The scalar figures are the best of several timing repeats (the least disturbed), in
microseconds per call. The batch figure is operating points per second of
``core.batch.evaluate_batch`` over one array, against the scalar ``evaluate`` rate.
"""

from __future__ import annotations

import math
import time
import timeit
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.table import Row, checked
from tract_estimator.config.params_file import load_params
from tract_estimator.core.batch import evaluate_batch
from tract_estimator.core.estimate import evaluate
from tract_estimator.core.model import VehicleModel
from tract_estimator.runtime import Estimator, GearSample, TorqueSample, WheelSpeedSample

SCALAR_TARGET_US = 10.0
"""Target: one scalar ``evaluate`` under this many microseconds."""

_STAMP_NS = 1_700_000_000_000_000_000
_SPEEDS = (30.0, 30.2, 31.5, 31.9)
"""A launch in first gear, rear wheels slipping a little (gillespie_rwd: 10 m/s)."""


@dataclass(frozen=True, slots=True)
class CoreCost:
    """Measured core costs.

    Attributes:
        evaluate_us: One ``core.estimate.evaluate`` [us].
        on_wheel_speeds_us: One ``Estimator.on_wheel_speeds`` with status bookkeeping [us].
        batch_points_per_s: Operating points per second of ``evaluate_batch``.
        batch_points: Points per batch call.
    """

    evaluate_us: float
    on_wheel_speeds_us: float
    batch_points_per_s: float
    batch_points: int


def _best_us(call: object, number: int, repeat: int) -> float:
    timer = timeit.Timer(call)  # type: ignore[arg-type]
    return min(timer.repeat(repeat=repeat, number=number)) / number * 1e6


def measure(params_path: Path, *, number: int = 20_000, repeat: int = 5,
            batch_points: int = 200_000) -> CoreCost:
    """Time the scalar and batch paths for the vehicle of ``params_path``."""
    params = load_params(params_path)
    model = VehicleModel.from_params(params)
    mu = model.friction_coefficient

    def scalar() -> None:
        evaluate(model, engine_torque_nm=150.0, gear=1, wheel_speeds_radps=_SPEEDS,
                 friction_coefficient=mu)

    estimator = Estimator(params)
    estimator.on_engine_torque(TorqueSample(stamp_ns=_STAMP_NS, torque_nm=150.0))
    estimator.on_gear(GearSample(stamp_ns=_STAMP_NS, gear=1))
    sample = WheelSpeedSample(stamp_ns=_STAMP_NS + 1_000_000, wheel_speeds_radps=_SPEEDS)

    def runtime() -> None:
        estimator.on_wheel_speeds(sample)

    evaluate_us = _best_us(scalar, number, repeat)
    on_wheel_speeds_us = _best_us(runtime, number, repeat)

    rng = np.random.default_rng(6)
    torque = rng.uniform(-50.0, 300.0, batch_points)
    gear = rng.integers(1, params.drivetrain.gear_count + 1, batch_points)
    speeds = rng.uniform(0.0, 80.0, (batch_points, 4))
    best = math.inf
    for _ in range(max(2, repeat // 2)):
        start = time.perf_counter()
        evaluate_batch(model, engine_torque_nm=torque, gear=gear, wheel_speeds_radps=speeds)
        best = min(best, time.perf_counter() - start)
    return CoreCost(evaluate_us=evaluate_us, on_wheel_speeds_us=on_wheel_speeds_us,
                    batch_points_per_s=batch_points / best, batch_points=batch_points)


def rows(cost: CoreCost) -> list[Row]:
    """The table rows of the core costs."""
    scalar_rate = 1e6 / cost.evaluate_us
    return [
        checked('core: evaluate, one scalar update [us]', f'{cost.evaluate_us:.2f}',
                f'{SCALAR_TARGET_US:g} (target)', cost.evaluate_us / SCALAR_TARGET_US,
                target=f'< {SCALAR_TARGET_US:g} us', test=lambda ratio: ratio < 1.0),
        Row('core: Estimator.on_wheel_speeds [us]', f'{cost.on_wheel_speeds_us:.2f}',
            f'{cost.evaluate_us:.2f} (evaluate)', cost.on_wheel_speeds_us / cost.evaluate_us),
        Row(f'core: evaluate_batch, {cost.batch_points} points [points/s]',
            f'{cost.batch_points_per_s:,.0f}', f'{scalar_rate:,.0f} (scalar evaluate)',
            cost.batch_points_per_s / scalar_rate),
    ]
