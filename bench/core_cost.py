"""Core cost: one scalar update (``evaluate``, ``Estimator.on_wheel_speeds``).

The figures are the best of several timing repeats (the least disturbed), in microseconds per
call.
"""

from __future__ import annotations

import timeit
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bench.table import Row, checked
from tract_estimator.config.params_file import load_params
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
    """

    evaluate_us: float
    on_wheel_speeds_us: float


def _best_us(call: Callable[[], object], number: int, repeat: int) -> float:
    timer = timeit.Timer(call)
    return min(timer.repeat(repeat=repeat, number=number)) / number * 1e6


def measure(params_path: Path, *, number: int = 20_000, repeat: int = 5) -> CoreCost:
    """Time the scalar paths for the vehicle of ``params_path``."""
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
    return CoreCost(evaluate_us=evaluate_us, on_wheel_speeds_us=on_wheel_speeds_us)


def rows(cost: CoreCost) -> list[Row]:
    """The table rows of the core costs."""
    return [
        checked('core: evaluate, one scalar update [us]', f'{cost.evaluate_us:.2f}',
                f'{SCALAR_TARGET_US:g} (target)', cost.evaluate_us / SCALAR_TARGET_US,
                target=f'< {SCALAR_TARGET_US:g} us', test=lambda ratio: ratio < 1.0),
        Row('core: Estimator.on_wheel_speeds [us]', f'{cost.on_wheel_speeds_us:.2f}',
            f'{cost.evaluate_us:.2f} (evaluate)', cost.on_wheel_speeds_us / cost.evaluate_us),
    ]
