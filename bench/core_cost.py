"""Core cost: one scalar ``evaluate``, and the Estimator per wheel-speed sample of a real stream.

The per-sample figure feeds the inputs of a committed bag with wheelspin (``rwd_wet_open``:
the observer, the online friction estimate and the pitch mode all work) into a fresh
``Estimator`` with the bag's parameter file, torque and gear callbacks included, and divides
by the wheel-speed samples. It runs on the build this process uses and, as the baseline, in a
child process on the Python source (``TRACT_ESTIMATOR_PURE_PYTHON=1``). Every figure is the best
of several repeats (the least disturbed), in microseconds.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import timeit
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from bench.table import Row, checked
from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.compiled import PURE_PYTHON_ENV, build_status
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.core.estimate import evaluate
from tract_estimator.core.model import VehicleModel
from tract_estimator.replay.conversions import InputMessage, fixed_layout, input_from_cdr
from tract_estimator.replay.offline import feed
from tract_estimator.runtime import Estimator, InputName, WheelSpeedSample

SCALAR_TARGET_US = 10.0
"""Target: one scalar ``evaluate`` under this many microseconds."""
PER_SAMPLE_TARGET_US = 20.0
"""Target: the Estimator per wheel-speed sample, friction estimate on, under this (issue 11)."""

_SPEEDS = (30.0, 30.2, 31.5, 31.9)
"""A launch in first gear, rear wheels slipping a little (gillespie_rwd: 10 m/s)."""
ROOT = Path(__file__).resolve().parent.parent
STREAM_BAG = ROOT / 'bags' / 'rwd_wet_open.mcap'
STREAM_PARAMS = ROOT / 'bags' / 'gillespie_rwd_wet.yaml'


@dataclass(frozen=True, slots=True)
class CoreCost:
    """Measured core costs.

    Attributes:
        evaluate_us: One ``core.estimate.evaluate`` [us].
        per_sample_us: The Estimator per wheel-speed sample of the stream, this build [us].
        pure_per_sample_us: The same on the Python source, in a child process [us].
        build: What this process runs (:func:`tract_estimator.compiled.build_status`).
    """

    evaluate_us: float
    per_sample_us: float
    pure_per_sample_us: float
    build: str


def _best_us(call: Callable[[], object], number: int, repeat: int) -> float:
    timer = timeit.Timer(call)
    return min(timer.repeat(repeat=repeat, number=number)) / number * 1e6


def stream_inputs(bag: Path) -> list[InputMessage]:
    """The input messages of ``bag`` in log-time order, decoded (our layouts only)."""
    messages = []
    with BagReader(bag) as reader:
        layouts = {channel.key: fixed_layout(channel) for channel in reader.channels}
        for message in reader.messages():
            name = message.channel.topic.rsplit('/', 1)[-1]
            layout = layouts[message.channel.key]
            if name in set(InputName) and layout is not None:
                decoded = input_from_cdr(InputName(name), layout, message.data,
                                         message.log_time_ns)
                if decoded is not None:
                    messages.append(decoded)
    return messages


def per_sample_us(bag: Path, params_path: Path, *, repeat: int) -> float:
    """Best time per wheel-speed sample of feeding ``bag``'s inputs to a fresh Estimator [us]."""
    params, settings = load_params(params_path), load_settings(params_path)
    messages = stream_inputs(bag)
    samples = sum(isinstance(message.sample, WheelSpeedSample) for message in messages)
    best = float('inf')
    for _ in range(repeat):
        estimator = Estimator(params, settings)
        start = time.perf_counter()
        for message in messages:
            feed(estimator, message)
        best = min(best, time.perf_counter() - start)
    return best / samples * 1e6


def pure_per_sample_us(bag: Path, params_path: Path, *, repeat: int) -> float:
    """:func:`per_sample_us` on the Python source, in a fresh interpreter [us]."""
    result = subprocess.run(
        [sys.executable, '-m', 'bench.core_cost', str(bag), str(params_path), str(repeat)],
        env={**os.environ, PURE_PYTHON_ENV: '1'}, cwd=ROOT, capture_output=True, text=True,
        check=True)
    report = json.loads(result.stdout)
    if not str(report['build']).startswith('pure Python'):
        raise RuntimeError(f'the pure-Python child ran {report["build"]}')
    return float(report['per_sample_us'])


def measure(params_path: Path, *, number: int = 20_000, repeat: int = 5) -> CoreCost:
    """Time ``evaluate`` for the vehicle of ``params_path`` and the stream per sample."""
    params = load_params(params_path)
    model = VehicleModel.from_params(params)
    mu = model.friction_coefficient

    def scalar() -> None:
        evaluate(model, engine_torque_nm=150.0, gear=1, wheel_speeds_radps=_SPEEDS,
                 friction_coefficient=mu)

    return CoreCost(
        evaluate_us=_best_us(scalar, number, repeat),
        per_sample_us=per_sample_us(STREAM_BAG, STREAM_PARAMS, repeat=repeat),
        pure_per_sample_us=pure_per_sample_us(STREAM_BAG, STREAM_PARAMS, repeat=repeat),
        build=build_status())


def rows(cost: CoreCost) -> list[Row]:
    """The table rows of the core costs."""
    stream = f'{STREAM_BAG.stem}, friction online'
    return [
        checked('core: evaluate, one scalar update [us]', f'{cost.evaluate_us:.2f}',
                f'{SCALAR_TARGET_US:g} (target)', cost.evaluate_us / SCALAR_TARGET_US,
                target=f'< {SCALAR_TARGET_US:g} us', test=lambda ratio: ratio < 1.0),
        checked(f'core: Estimator per wheel-speed sample ({stream}) [us]',
                f'{cost.per_sample_us:.2f}', f'{PER_SAMPLE_TARGET_US:g} (target)',
                cost.per_sample_us / PER_SAMPLE_TARGET_US,
                target=f'< {PER_SAMPLE_TARGET_US:g} us', test=lambda ratio: ratio < 1.0),
        Row('core: the same on the Python source [us]', f'{cost.pure_per_sample_us:.2f}',
            f'{cost.per_sample_us:.2f} ({cost.build})',
            cost.pure_per_sample_us / cost.per_sample_us),
    ]


def main(argv: Sequence[str]) -> int:
    """``python -m bench.core_cost BAG PARAMS REPEAT``: the per-sample cost as a JSON line."""
    bag, params_path, repeat = argv
    cost = per_sample_us(Path(bag), Path(params_path), repeat=int(repeat))
    print(json.dumps({'per_sample_us': cost, 'build': build_status()}))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
