"""Closed-loop scenarios: a simulator scenario plus the speed a launch is timed to.

Each wraps a :class:`tract_estimator.sim.Scenario`: its friction profile is the truth the
simulated car drives on, its torque profile the driver's request (which the controller then
limits), and its parameter file (``examples/prototype/``) both the simulated vehicle and what
the estimator believes, ``road.friction_coefficient`` included, plus the ``controller.*``
group. ``rwd_ice_optimistic`` is the case a feed-forward cap cannot handle alone: the file says
mu 0.15 where the road gives 0.1.

The driver floors the pedal 0.2 s after the start: the torque rises to full over 0.1 s and is
held; on wet and ice full torque is several times what the tires can pass in first gear.
"""

from __future__ import annotations

from dataclasses import dataclass

from tract_estimator.sim.scenarios import FrictionProfile, GearSchedule, Scenario, TorqueProfile


def _kmh(speed_kmh: float) -> float:
    return speed_kmh / 3.6


@dataclass(frozen=True, slots=True)
class PrototypeScenario:
    """One closed-loop launch.

    Attributes:
        scenario: Vehicle file, driver torque, gears, true friction and longest duration.
        target_speed_mps: The launch is timed to this true speed [m/s], and ends there.
    """

    scenario: Scenario
    target_speed_mps: float

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.scenario.name

    @property
    def description(self) -> str:
        """One line for ``tract prototype --list``."""
        return self.scenario.description


def _full_throttle(torque_nm: float) -> TorqueProfile:
    return TorqueProfile(((0.0, 0.0), (0.2, 0.0), (0.3, torque_nm)))


_FIRST_GEAR = GearSchedule(((0.0, 1),))
_RWD_FULL_TORQUE_NM = 260.0
_FWD_FULL_TORQUE_NM = 200.0

PROTOTYPE_SCENARIOS: tuple[PrototypeScenario, ...] = (
    PrototypeScenario(Scenario(
        name='rwd_dry',
        description='Gillespie RWD car, open diff, dry road (mu 0.9): full torque (260 N m) '
                    'stays within the limit; 1-2 shift at 5 s; timed to 100 km/h',
        params='examples/prototype/rwd_dry.yaml', duration_s=12.0,
        torque=_full_throttle(_RWD_FULL_TORQUE_NM), gears=GearSchedule(((0.0, 1), (5.0, 2))),
        friction=FrictionProfile(((0.0, 0.9),))), target_speed_mps=_kmh(100.0)),
    PrototypeScenario(Scenario(
        name='rwd_wet',
        description='The same car on a wet road (mu 0.5): full torque is 1.6 times the '
                    'first-gear limit; timed to 60 km/h in first',
        params='examples/prototype/rwd_wet.yaml', duration_s=10.0,
        torque=_full_throttle(_RWD_FULL_TORQUE_NM), gears=_FIRST_GEAR,
        friction=FrictionProfile(((0.0, 0.5),))), target_speed_mps=_kmh(60.0)),
    PrototypeScenario(Scenario(
        name='rwd_ice',
        description='The same car on ice (mu 0.1): full torque is 8 times the limit; timed to '
                    '20 km/h',
        params='examples/prototype/rwd_ice.yaml', duration_s=16.0,
        torque=_full_throttle(_RWD_FULL_TORQUE_NM), gears=_FIRST_GEAR,
        friction=FrictionProfile(((0.0, 0.1),))), target_speed_mps=_kmh(20.0)),
    PrototypeScenario(Scenario(
        name='rwd_ice_optimistic',
        description='rwd_ice with the friction coefficient set 50 % too high (believed 0.15, '
                    'true 0.1): the cap alone lets the wheels spin',
        params='examples/prototype/rwd_ice_optimistic.yaml', duration_s=16.0,
        torque=_full_throttle(_RWD_FULL_TORQUE_NM), gears=_FIRST_GEAR,
        friction=FrictionProfile(((0.0, 0.1),))), target_speed_mps=_kmh(20.0)),
    PrototypeScenario(Scenario(
        name='fwd_ice',
        description='Gillespie FWD car, open diff, on ice (mu 0.1): full torque (200 N m) is 7 '
                    'times the limit; timed to 20 km/h',
        params='examples/prototype/fwd_ice.yaml', duration_s=14.0,
        torque=_full_throttle(_FWD_FULL_TORQUE_NM), gears=_FIRST_GEAR,
        friction=FrictionProfile(((0.0, 0.1),))), target_speed_mps=_kmh(20.0)),
)
"""The closed-loop scenarios, in the order ``tract prototype --list`` shows them."""


def prototype_scenario(name: str) -> PrototypeScenario:
    """The scenario called ``name``; KeyError listing the known names otherwise."""
    for candidate in PROTOTYPE_SCENARIOS:
        if candidate.name == name:
            return candidate
    known = ', '.join(candidate.name for candidate in PROTOTYPE_SCENARIOS)
    raise KeyError(f'no prototype scenario {name!r}; known: {known}')
