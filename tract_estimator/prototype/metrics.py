"""Launch metrics of a closed-loop run, the traction-limited ideal, and the comparison table.

All metrics use the simulator's truth, not the estimate. Definitions (``s(t)`` is the largest
true slip ratio among the driven wheels; every control instant stands for one output period):

* time and distance to the target speed: when the true speed first reaches the scenario's
  target, interpolated linearly between the two control instants around it; None if never;
* peak and mean slip: the largest and the mean ``s(t)`` from the driver's first torque request
  to the end of the run;
* time above target: how long ``s(t)`` exceeds ``controller.target_slip``;
* traction use: the mean of true drive force / true traction limit over the instants at which
  the driver's request (after the shift torque cut) exceeds the true torque cap, the torque
  that would put exactly the true limit on the road in the engaged gear (core's
  ``torque_cap_nm`` at the true friction); None if the driver never asks for more.

The ideal is the traction-limited launch: the limit force held all the way, ``(M + M_nd)
dv/dt = F_limit(v) - R(v)`` with the core's limit at the true friction and its road load,
integrated (RK4, 1 ms) from rest at the driver's first request to the target speed. It ignores
the engine's torque, gear shifts and the wheels' spin-up, so no controller can beat it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from tract_estimator.core.cap import torque_cap_nm
from tract_estimator.core.drive import accel_mps2
from tract_estimator.core.limits import traction_limit
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.slip import drive_slip

if TYPE_CHECKING:
    from tract_estimator.core.params import TractionParams
    from tract_estimator.prototype.loop import ClosedLoopRun, LoopSample
    from tract_estimator.prototype.scenarios import PrototypeScenario

IDEAL_STEP_S = 0.001
"""Integration step of the ideal launch [s]."""
IDEAL_LIMIT_S = 600.0
"""Longest ideal launch integrated before giving up [s]."""


@dataclass(frozen=True, slots=True)
class LaunchMetrics:
    """How well one run launched.

    Attributes:
        controller: The controller's label.
        time_to_target_s: Time from the start to the target speed [s]; None if not reached.
        distance_to_target_m: Distance covered by then [m]; None if not reached.
        peak_slip: Largest driven-wheel slip ratio (truth).
        mean_slip: Mean driven-wheel slip ratio (truth).
        time_above_target_s: Time with the driven-wheel slip above the target [s].
        traction_use: Mean true drive force / true limit while the driver asks for more than
            the limit; None if the driver never did.
        demand_over_limit_s: How long the driver asked for more than the limit [s].
        end_time_s: Time of the last control instant [s].
    """

    controller: str
    time_to_target_s: float | None
    distance_to_target_m: float | None
    peak_slip: float
    mean_slip: float
    time_above_target_s: float
    traction_use: float | None
    demand_over_limit_s: float
    end_time_s: float

    def as_dict(self) -> dict[str, Any]:
        """The metrics as JSON-compatible data."""
        return asdict(self)


@dataclass(frozen=True, slots=True)
class IdealLaunch:
    """The traction-limited launch of a scenario.

    Attributes:
        start_s: When the driver first asks for torque [s]: where the ideal starts from rest.
        time_to_target_s: Time from the run's start to the target speed [s].
        distance_to_target_m: Distance covered by then [m].
    """

    start_s: float
    time_to_target_s: float
    distance_to_target_m: float


def driven_slip(sample: LoopSample, driven_wheels: Sequence[bool]) -> float:
    """The largest true slip among the driven wheels at one instant, in the drive direction."""
    return drive_slip(sample.sim.slip_ratio, driven_wheels, sample.sim.gear)


def true_torque_cap_nm(model: VehicleModel, sample: LoopSample) -> float:
    """The torque that puts exactly the true traction limit on the road [N m] (inf in neutral)."""
    gear = model.gear(sample.sim.gear)
    speed = abs(sample.sim.speed_mps)
    limit = traction_limit(model, friction_coefficient=sample.sim.friction_coefficient,
                           direction=gear.direction or 1, speed_mps=speed)
    return torque_cap_nm(model, gear, limit, speed_mps=speed)


def _crossing(samples: Sequence[LoopSample], target_mps: float) -> tuple[float, float] | None:
    """(time, distance) where the true speed first reaches ``target_mps``, interpolated."""
    previous = None
    for sample in samples:
        sim = sample.sim
        if sim.speed_mps >= target_mps:
            if previous is None or sim.speed_mps == previous.speed_mps:
                return sim.time_s, sim.distance_m
            fraction = (target_mps - previous.speed_mps) / (sim.speed_mps - previous.speed_mps)
            return (previous.time_s + fraction * (sim.time_s - previous.time_s),
                    previous.distance_m + fraction * (sim.distance_m - previous.distance_m))
        previous = sim
    return None


def launch_metrics(run: ClosedLoopRun, *, target_slip: float) -> LaunchMetrics:
    """The metrics of one run (see the module docstring for the definitions)."""
    samples = run.samples
    period = run.settings.output_period_s
    model = VehicleModel.from_params(run.params)
    gears = run.scenario.scenario.gears
    start = next((index for index, sample in enumerate(samples)
                  if sample.driver_torque_nm > 0.0), len(samples))
    slips = [driven_slip(sample, run.driven_wheels) for sample in samples[start:]]
    uses = []
    for sample in samples:
        request = sample.driver_torque_nm * gears.torque_factor(sample.time_s)
        if request > true_torque_cap_nm(model, sample) and sample.sim.traction_limit_n > 0.0:
            uses.append(sample.sim.drive_force_n / sample.sim.traction_limit_n)
    crossing = _crossing(samples, run.scenario.target_speed_mps)
    return LaunchMetrics(
        controller=run.controller,
        time_to_target_s=crossing[0] if crossing else None,
        distance_to_target_m=crossing[1] if crossing else None,
        peak_slip=max(slips, default=0.0),
        mean_slip=math.fsum(slips) / len(slips) if slips else 0.0,
        time_above_target_s=period * sum(1 for slip in slips if slip > target_slip),
        traction_use=math.fsum(uses) / len(uses) if uses else None,
        demand_over_limit_s=period * len(uses),
        end_time_s=samples[-1].time_s if samples else 0.0)


def ideal_launch(scenario: PrototypeScenario, params: TractionParams) -> IdealLaunch:
    """The traction-limited launch from rest at the driver's first request to the target.

    Raises:
        ValueError: The driver never asks for torque, or the limit cannot reach the target
            speed (road load as large as the limit, or not within :data:`IDEAL_LIMIT_S`).
    """
    model = VehicleModel.from_params(params)
    sim = scenario.scenario
    points = sim.torque.points
    start = next((time for time, torque in points if torque > 0.0), None)
    if start is None:
        raise ValueError(f'scenario {scenario.name}: the driver never asks for torque')
    # The profile is piecewise linear: torque first becomes positive just after the last
    # zero point before the first positive one.
    zeros = [time for time, torque in points if time <= start and torque <= 0.0]
    start = max(zeros, default=start)

    def accel(speed: float, distance: float) -> float:
        mu = sim.friction.friction_at(distance)
        limit = traction_limit(model, friction_coefficient=mu, direction=1, speed_mps=speed)
        return accel_mps2(model, limit.force_n, direction=1, speed_mps=speed)

    dt, target = IDEAL_STEP_S, scenario.target_speed_mps
    speed = distance = elapsed = 0.0
    while speed < target:
        k1v, k1x = accel(speed, distance), speed
        if k1v <= 0.0 or elapsed > IDEAL_LIMIT_S:
            raise ValueError(f'scenario {scenario.name}: the traction limit does not reach '
                             f'{target:.2f} m/s (stuck at {speed:.2f} m/s after {elapsed:g} s)')
        k2v = accel(speed + 0.5 * dt * k1v, distance + 0.5 * dt * k1x)
        k2x = speed + 0.5 * dt * k1v
        k3v = accel(speed + 0.5 * dt * k2v, distance + 0.5 * dt * k2x)
        k3x = speed + 0.5 * dt * k2v
        k4v = accel(speed + dt * k3v, distance + dt * k3x)
        k4x = speed + dt * k3v
        next_speed = speed + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        next_distance = distance + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        if next_speed >= target:
            fraction = (target - speed) / (next_speed - speed)
            return IdealLaunch(start_s=start, time_to_target_s=start + elapsed + fraction * dt,
                               distance_to_target_m=distance + fraction * (next_distance
                                                                           - distance))
        speed, distance, elapsed = next_speed, next_distance, elapsed + dt
    return IdealLaunch(start_s=start, time_to_target_s=start, distance_to_target_m=0.0)


def _cell(value: float | None, width: int, digits: int) -> str:
    return f'{"-":>{width}}' if value is None else f'{value:{width}.{digits}f}'


def format_table(scenario: PrototypeScenario, params: TractionParams,
                 metrics: Sequence[LaunchMetrics], *, target_slip: float,
                 ideal: IdealLaunch | None = None, live: bool = False) -> str:
    """The comparison table ``tract prototype`` prints, one row per run (and the ideal)."""
    sim = scenario.scenario
    width = max([22, *(len(item.controller) + 2 for item in metrics)])
    true_mu = ', '.join(f'{mu:g}' for _, mu in sim.friction.segments)
    believed = params.road.friction_coefficient
    lines = [
        f'{scenario.name}: {scenario.description}',
        f'true mu {true_mu}, believed {believed:g}; target {scenario.target_speed_mps * 3.6:g} '
        f'km/h; target slip {target_slip:g}; estimator '
        f'{"the node, through DDS (--live)" if live else "in process"}',
        '',
        f'{"controller":<{width}}{"time [s]":>9}{"dist [m]":>10}{"peak slip":>11}'
        f'{"mean slip":>11}{"slip>tgt [s]":>14}{"traction use":>14}',
    ]
    for item in metrics:
        lines.append(
            f'{item.controller:<{width}}{_cell(item.time_to_target_s, 9, 2)}'
            f'{_cell(item.distance_to_target_m, 10, 1)}{item.peak_slip:11.3f}'
            f'{item.mean_slip:11.3f}{item.time_above_target_s:14.2f}'
            f'{_cell(item.traction_use, 14, 3)}')
    if ideal is not None:
        lines.append(f'{"ideal (limit held)":<{width}}{ideal.time_to_target_s:9.2f}'
                     f'{ideal.distance_to_target_m:10.1f}')
    return '\n'.join(lines)


def metrics_json(scenario: PrototypeScenario, metrics: Sequence[LaunchMetrics], *,
                 ideal: IdealLaunch | None, live: bool) -> str:
    """The metrics of a comparison as one JSON object."""
    document = {
        'scenario': scenario.name,
        'target_speed_mps': scenario.target_speed_mps,
        'live': live,
        'runs': [item.as_dict() for item in metrics],
        'ideal': None if ideal is None else asdict(ideal),
    }
    return json.dumps(document, indent=2)
