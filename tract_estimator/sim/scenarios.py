"""Scenario definitions as data: vehicle parameter file, driver torque, gears and road friction.

Each scenario names the ROS parameter file of its vehicle (repository-relative). The simulator
takes the vehicle and drivetrain from that file and the *true* road friction from the
scenario's friction profile; the same file is what the estimator is given on replay, so its
``road.friction_coefficient`` is what the node believes, which may differ from the truth (see
``mu_step_dry_to_ice``).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

from tract_estimator.sim.tire import LoadSensitiveTire, Tire


def _interpolate(points: tuple[tuple[float, float], ...], x: float) -> float:
    """Piecewise-linear value at ``x`` through ``points`` (x ascending), held at both ends."""
    xs = [point[0] for point in points]
    index = bisect.bisect_right(xs, x)
    if index == 0:
        return points[0][1]
    if index == len(points):
        return points[-1][1]
    (x0, y0), (x1, y1) = points[index - 1], points[index]
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


@dataclass(frozen=True, slots=True)
class TorqueProfile:
    """Driver's requested transmission-input torque over time, piecewise linear.

    Attributes:
        points: ``(time_s, torque_nm)`` pairs, time ascending; held before the first and after
            the last.
    """

    points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        """Check the points are time-ordered."""
        times = [time for time, _ in self.points]
        if not self.points or times != sorted(times):
            raise ValueError(f'torque profile points {self.points!r}: need at least one, '
                             'in ascending time')

    def torque_nm(self, time_s: float) -> float:
        """Requested torque [N m] at ``time_s``."""
        return _interpolate(self.points, time_s)


@dataclass(frozen=True, slots=True)
class GearSchedule:
    """Gear changes at fixed times (a driver's, or a gearbox controller's, decisions).

    Attributes:
        shifts: ``(time_s, gear)`` pairs, time ascending; the first applies from t = 0.
        torque_cut_s: Around each change the torque is ramped to zero over this long before
            the change and back over as long after it (clutch open, throttle lifted) [s].
    """

    shifts: tuple[tuple[float, int], ...]
    torque_cut_s: float = 0.15

    def __post_init__(self) -> None:
        """Check the shifts are time-ordered and start at t = 0."""
        times = [time for time, _ in self.shifts]
        if not self.shifts or times != sorted(times) or times[0] != 0.0:
            raise ValueError(f'gear schedule {self.shifts!r}: need ascending times from 0.0')

    def gear(self, time_s: float) -> int:
        """Engaged gear at ``time_s``."""
        index = bisect.bisect_right([time for time, _ in self.shifts], time_s) - 1
        return self.shifts[max(index, 0)][1]

    def torque_factor(self, time_s: float) -> float:
        """Factor 0..1 on the driver's torque from the shift torque cuts at ``time_s``."""
        factor = 1.0
        for shift_time, _ in self.shifts[1:]:
            distance = abs(time_s - shift_time)
            if distance < self.torque_cut_s:
                factor = min(factor, distance / self.torque_cut_s)
        return factor


@dataclass(frozen=True, slots=True)
class FrictionProfile:
    """True peak tire-road friction along the road, a step function of distance.

    Attributes:
        segments: ``(start_m, friction_coefficient)`` pairs, start ascending; the first applies
            from the start (distance 0 is the front axle's starting position).
    """

    segments: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        """Check the segments are ordered and the friction values physical."""
        starts = [start for start, _ in self.segments]
        if not self.segments or starts != sorted(starts):
            raise ValueError(f'friction segments {self.segments!r}: need ascending starts')
        for _, mu in self.segments:
            if not 0.0 < mu <= 2.0:
                raise ValueError(f'friction coefficient {mu!r}: must be in (0, 2]')

    def friction_at(self, distance_m: float) -> float:
        """Peak friction coefficient at ``distance_m`` along the road."""
        index = bisect.bisect_right([start for start, _ in self.segments], distance_m) - 1
        return self.segments[max(index, 0)][1]


@dataclass(frozen=True, slots=True)
class Scenario:
    """One simulated run, written to ``bags/<name>.mcap``.

    Attributes:
        name: File stem of the bag.
        description: One line for ``bags/README.md`` and ``tract sim --list``.
        params: Repository-relative ROS parameter file of the vehicle (and of the estimator on
            replay).
        duration_s: Simulated time [s].
        torque: Driver's requested torque.
        gears: Gear schedule.
        friction: True road friction along the road.
        tire: The tire model, when not the simulator settings' (:class:`MagicFormula`).
    """

    name: str
    description: str
    params: str
    duration_s: float
    torque: TorqueProfile
    gears: GearSchedule
    friction: FrictionProfile
    tire: Tire | None = None


_LAUNCH = GearSchedule(((0.0, 1), (4.0, 2)))

SCENARIOS: tuple[Scenario, ...] = (
    Scenario(
        name='rwd_dry_launch',
        description="Gillespie RWD car, open diff, the book's road (mu 0.62): a launch that "
                    'stays below the traction limit, then second gear',
        params='config/gillespie_rwd.yaml', duration_s=10.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (1.5, 150.0), (8.0, 150.0),
                              (9.0, 60.0))),
        gears=_LAUNCH, friction=FrictionProfile(((0.0, 0.62),))),
    Scenario(
        name='rwd_wet_open',
        description='Gillespie RWD car, open diff, wet road (mu 0.5): full torque spins the '
                    'lightly loaded rear wheel',
        params='bags/gillespie_rwd_wet.yaml', duration_s=10.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (1.5, 260.0), (6.0, 260.0),
                              (7.0, 60.0))),
        gears=_LAUNCH, friction=FrictionProfile(((0.0, 0.5),))),
    Scenario(
        name='rwd_wet_locked',
        description='The same car and road with a locked rear differential: both rear wheels '
                    'spin together',
        params='bags/gillespie_rwd_wet_locked.yaml', duration_s=10.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (1.5, 260.0), (6.0, 260.0),
                              (7.0, 60.0))),
        gears=_LAUNCH, friction=FrictionProfile(((0.0, 0.5),))),
    Scenario(
        name='fwd_ice_launch',
        description='Gillespie FWD car on ice (mu 0.1): a gentle launch that the front wheels '
                    'cannot hold',
        params='bags/gillespie_fwd_ice.yaml', duration_s=10.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (2.0, 60.0), (8.0, 60.0),
                              (9.0, 0.0))),
        gears=GearSchedule(((0.0, 1),)), friction=FrictionProfile(((0.0, 0.1),))),
    Scenario(
        name='awd_launch',
        description='Modern AWD hatchback (40:60 split, rear LSD), dry road: a hard launch at '
                    'the limit, then two upshifts',
        params='config/modern_awd.yaml', duration_s=10.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (1.5, 450.0), (10.0, 450.0))),
        gears=GearSchedule(((0.0, 1), (3.0, 2), (6.5, 3))),
        friction=FrictionProfile(((0.0, 0.9),))),
    Scenario(
        name='shifts_all_gears',
        description='Default RWD saloon, dry road: moderate torque through all five gears',
        params='config/default.yaml', duration_s=20.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (1.5, 170.0), (20.0, 170.0))),
        gears=GearSchedule(((0.0, 1), (3.0, 2), (6.5, 3), (10.5, 4), (15.0, 5))),
        friction=FrictionProfile(((0.0, 0.8),))),
    Scenario(
        name='mu_step_dry_to_ice',
        description='Default RWD saloon believing a dry road (mu 0.9) drives onto ice (mu 0.1) '
                    'at 25 m: the estimate stays optimistic while the wheels spin',
        params='bags/default_dry.yaml', duration_s=10.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (1.5, 150.0), (10.0, 150.0))),
        gears=GearSchedule(((0.0, 1), (4.0, 2))),
        friction=FrictionProfile(((0.0, 0.9), (25.0, 0.1)))),
    Scenario(
        name='rwd_wet_burckhardt',
        description='Gillespie RWD car on a wet road (mu 0.5) with a load-sensitive Burckhardt '
                    'tire (its spinning force falls to 0.65 of the peak): full torque spins the '
                    'light rear wheel',
        params='bags/gillespie_rwd_wet.yaml', duration_s=10.0,
        torque=TorqueProfile(((0.0, 0.0), (0.5, 0.0), (1.5, 260.0), (6.0, 260.0),
                              (7.0, 60.0))),
        gears=_LAUNCH, friction=FrictionProfile(((0.0, 0.5),)),
        tire=LoadSensitiveTire(nominal_load_n=3900.0)),
)
"""The committed scenarios of ``bags/``, in the order ``bags/README.md`` lists them."""


def scenario(name: str) -> Scenario:
    """The scenario called ``name``; KeyError listing the known names otherwise."""
    for candidate in SCENARIOS:
        if candidate.name == name:
            return candidate
    known = ', '.join(candidate.name for candidate in SCENARIOS)
    raise KeyError(f'no scenario {name!r}; known: {known}')
