"""The online friction estimate and the loads against a simulator the project did not write.

The bags of ``bags/independent/`` come from the CommonRoad multi-body model (Magic Formula tire,
suspension pitch, four wheel spins); their truth (normal and longitudinal forces, peak mu,
slip) and the intervals in which the driven tires are past their force peak are beside each
bag. Acceptance of issue 11: identification within +-20 % of the true peak mu within 0.3 s of
passing the peak, source PEAK; margin <= 0 while past the peak; no false alarm on dry grip; the
cap within 20 % of ``tract limits --mu <true mu>`` after identification.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.core.friction import FrictionSource
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.steady_state import steady_state_limits
from tract_estimator.messages.cdr import decode
from tract_estimator.messages.layouts import layout_of
from tract_estimator.runtime import (
    Estimator,
    GearSample,
    OutputRecord,
    Status,
    TorqueSample,
    WheelSpeedSample,
)

FOLDER = Path(__file__).resolve().parents[2] / 'bags' / 'independent'
BAGS = sorted(path.stem for path in FOLDER.glob('*.mcap'))
SPINS = [name for name in BAGS
         if json.loads((FOLDER / f'{name}.truth.json').read_text())['past_peak_intervals_s']]

IDENTIFY_WITHIN_S = 0.3
MU_TOLERANCE = 0.2
DETECTION_SAMPLES = 2
"""Samples a past-the-peak tire may go unflagged: the slip must be seen to run away."""


@dataclass(frozen=True)
class Sample:
    """One output with the truth of its stamp."""

    time_s: float
    record: OutputRecord
    true_mu: float
    true_loads_n: tuple[float, ...]


@functools.cache
def replay(name: str) -> tuple[tuple[Sample, ...], dict[str, Any]]:
    """Every output of the bag's replay through the Estimator, beside the truth."""
    params_path = FOLDER / f'{name}.yaml'
    estimator = Estimator(load_params(params_path), load_settings(params_path))
    truth: dict[int, tuple[float, ...]] = {}
    loads: dict[int, tuple[float, ...]] = {}
    records: list[OutputRecord] = []
    with BagReader(FOLDER / f'{name}.mcap') as reader:
        for message in reader.messages():
            layout = layout_of(message.channel.type_name)
            assert layout is not None
            decoded = decode(layout, message.data)
            assert decoded is not None
            header, values = decoded
            topic = message.channel.topic
            if topic == '/engine_torque':
                estimator.on_engine_torque(TorqueSample(header.stamp_ns, float(values[0])))
            elif topic == '/gear':
                estimator.on_gear(GearSample(header.stamp_ns, int(values[0])))
            elif topic == '/wheel_speeds':
                speeds = (float(values[0]), float(values[1]), float(values[2]),
                          float(values[3]))
                records.append(estimator.on_wheel_speeds(
                    WheelSpeedSample(header.stamp_ns, speeds)).record)
            elif topic == '/truth/traction_state':
                truth[header.stamp_ns] = tuple(float(value) for value in values)
            elif topic == '/truth/wheel_loads':
                loads[header.stamp_ns] = tuple(float(value) for value in values)
    start = records[0].stamp_ns
    samples = tuple(Sample((record.stamp_ns - start) * 1e-9, record, truth[record.stamp_ns][5],
                           loads[record.stamp_ns]) for record in records)
    return samples, json.loads((FOLDER / f'{name}.truth.json').read_text())


def _inside(time_s: float, intervals: list[list[float]], *, after_start_s: float = 0.0) -> bool:
    return any(start + after_start_s <= time_s <= end for start, end in intervals)


@pytest.mark.parametrize('name', SPINS)
def test_passing_the_peak_identifies_the_new_mu(name: str) -> None:
    """Within 0.3 s of the tires passing their peak the estimate is within 20 %, source PEAK."""
    samples, info = replay(name)
    for start, end in info['past_peak_intervals_s']:
        check = min(start + IDENTIFY_WITHIN_S, end)
        sample = next(sample for sample in samples if sample.time_s >= check - 1e-9)
        error = sample.record.friction_coefficient / sample.true_mu - 1.0
        assert abs(error) <= MU_TOLERANCE, f'{name} at {sample.time_s:.2f} s: {error:+.1%}'
        assert sample.record.friction_source is FrictionSource.PEAK


@pytest.mark.parametrize('name', SPINS)
def test_margin_is_not_positive_while_past_the_peak(name: str) -> None:
    """Once a tire has been past its peak for two samples, the margin is <= 0 until it is not."""
    samples, info = replay(name)
    period = samples[1].time_s - samples[0].time_s
    lag = DETECTION_SAMPLES * period
    positive = [sample.time_s for sample in samples
                if _inside(sample.time_s, info['past_peak_intervals_s'], after_start_s=lag)
                and sample.record.margin > 0.0]
    ends = [end for _, end in info['past_peak_intervals_s']]
    # The last samples of an interval may be the tire regaining grip within one sample.
    unexplained = [time for time in positive
                   if not any(end - lag <= time <= end for end in ends)]
    assert unexplained == []


@pytest.mark.parametrize('name', SPINS)
def test_cap_after_identification_is_that_of_the_true_mu(name: str) -> None:
    """After identification the cap is within 20 % of tract limits' at the true mu."""
    samples, info = replay(name)
    model = VehicleModel.from_params(load_params(FOLDER / f'{name}.yaml'))
    checked = 0
    starts = [start for start, _ in info['past_peak_intervals_s']]
    spun_on = {start: next(sample.true_mu for sample in samples if sample.time_s >= start)
               for start in starts}
    for sample in samples:
        record = sample.record
        if not _inside(sample.time_s, info['past_peak_intervals_s'],
                       after_start_s=IDENTIFY_WITHIN_S) or record.gear < 1:
            continue
        start = max(start for start in starts if start <= sample.time_s)
        if sample.true_mu != spun_on[start]:
            continue  # the road changed under the spinning tires: nothing identified it yet
        limits = steady_state_limits(model, friction_coefficient=sample.true_mu)
        expected = limits.torque_caps_nm[record.gear - 1]
        assert abs(record.torque_cap_nm / expected - 1.0) <= MU_TOLERANCE, (
            f'{name} at {sample.time_s:.2f} s: cap {record.torque_cap_nm:.1f} N m, '
            f'at the true mu {expected:.1f}')
        checked += 1
    assert checked > 0


def test_dry_grip_is_no_false_alarm() -> None:
    """A gripping dry launch and its shift: never below 90 % of the prior, never past a peak."""
    samples, info = replay('rwd_dry_grip_launch')
    prior = info['prior_friction_coefficient']
    assert all(sample.record.friction_coefficient >= 0.9 * prior for sample in samples)
    assert all(sample.record.margin > 0.0 for sample in samples)
    assert all(sample.record.friction_source is not FrictionSource.PEAK for sample in samples)


@pytest.mark.parametrize('name', BAGS)
def test_the_estimate_never_rises_above_the_truth_unexcited(name: str) -> None:
    """No estimate above the prior; after a spin, none above the truth it identified."""
    samples, info = replay(name)
    prior = info['prior_friction_coefficient']
    identified = False
    for sample in samples:
        record = sample.record
        identified = identified or record.friction_source is FrictionSource.PEAK
        assert record.friction_coefficient <= prior + 1e-9
        if identified and record.friction_source is not FrictionSource.PRIOR:
            assert record.friction_coefficient <= sample.true_mu * (1.0 + MU_TOLERANCE)


def _load_errors(name: str, *, spinning: bool) -> list[float]:
    samples, info = replay(name)
    errors: list[float] = []
    for sample in samples:
        if sample.record.status is not Status.OK or (
                _inside(sample.time_s, info['past_peak_intervals_s']) != spinning):
            continue
        errors.extend(estimate / true - 1.0 for estimate, true in
                      zip(sample.record.wheel_loads_n, sample.true_loads_n, strict=True))
    return errors


@pytest.mark.parametrize('name', BAGS)
def test_loads_follow_the_independent_model(name: str) -> None:
    """Load RMS within 3 % of the multi-body model while the tires grip, 5 % while they spin."""
    for spinning, tolerance in ((False, 0.03), (True, 0.05)):
        errors = _load_errors(name, spinning=spinning)
        if errors:
            rms = math.sqrt(sum(error * error for error in errors) / len(errors))
            assert rms <= tolerance, f'{name} {"spinning" if spinning else "gripping"}: {rms:.2%}'
