"""Bags from a vehicle simulator this project did not write: the CommonRoad multi-body model.

The project's own simulator (``tract_estimator.sim``) takes its true loads from the estimator's
load model and its tire peak from ``mu F_z``, so it cannot test load transfer or a friction
estimator honestly. This script drives ``vehicle_dynamics_mb`` of the ``commonroad-vehicle-models``
package (sprung mass with pitch and heave, two unsprung axles, four wheel spins, Pacejka's Magic
Formula tire) in straight lines and records, per scenario, a ROS 2 bag with the estimator's
inputs and the model's own truth, the parameter file that describes the car to the estimator,
and a small JSON summary of the truth. Nothing of the project is used to make them: the bags are
written with ``mcap_ros2.writer.Writer`` from the installed message definitions.

How the model is driven (see ``bags/independent/README.md``):

* lateral, yaw and roll states and their rates are held at zero (a straight-line run; left
  free, a rear-drive car that spins its wheels yaws out);
* fixed-step classic Runge-Kutta, :data:`STEP_S` = 0.25 ms (the wheel-spin time constant is
  about 1 ms at 5 m/s and shorter at low speed), so the output is deterministic;
* the package's acceleration input is left at zero and the wheel torques are added to its wheel
  equations directly, split between the axles by the parameter set's ``T_se`` and equally
  between the wheels of an axle, as the package does (an open differential on a
  chassis-mounted axle); that is the package's own path ``T_E = m R_w u_2`` without its
  acceleration constraint;
* a surface change replaces the tire's peak ``p_dx1`` (the friction coefficient of this Magic
  Formula, which has no load sensitivity) and scales its slip stiffness ``p_kx1`` by
  ``sqrt(mu / mu_dry)``, under all four wheels at once (the model has one tire parameter set);
* the model switches to a kinematic model below 0.1 m/s, where its tires have no slip, so every
  run starts rolling (1 m/s for the launches).

Examples::

    .venv/bin/python tools/independent_sim.py --all --out-dir bags/independent
    .venv/bin/python tools/independent_sim.py rwd_dry_to_ice --out-dir /tmp/bags
    .venv/bin/python tools/independent_sim.py --check --out-dir bags/independent
"""

from __future__ import annotations

import argparse
import bisect
import itertools
import json
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap_ros2.writer import Writer
from vehiclemodels.parameters_vehicle1 import parameters_vehicle1
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
from vehiclemodels.utils.tire_model import formula_longitudinal
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

from tract_estimator.bag.output import atomic_output

MODEL_GRAVITY_MPS2 = 9.81
"""The gravity constant ``vehicle_dynamics_mb`` uses [m/s^2]."""

STEP_S = 0.25e-3
"""Integration step [s]: fixed, 40 steps per sample."""

SAMPLE_PERIOD_S = 0.01
"""Wheel speeds, torque and truth are recorded at 100 Hz."""

STEPS_PER_SAMPLE = round(SAMPLE_PERIOD_S / STEP_S)

GEAR_PERIOD_SAMPLES = 10
"""Gear is recorded every 10th sample (10 Hz) and on every change."""

EPOCH_NS = 1_700_000_000_000_000_000
"""Stamp of t = 0 in every bag: 2023-11-14T22:13:20Z, never the wall clock."""

FRAME_ID = 'base_link'

DELAY_NS = {'engine_torque': 200_000, 'gear': 300_000, 'wheel_speeds': 500_000}
"""Log time minus stamp per topic [ns]: the torque of a tick is logged before its wheel speeds.
The truth topics share the wheel speeds' delay."""

SLIP_SPEED_FLOOR_MPS = 0.5
"""Truth slip is ``(omega r - v) / max(|v|, 0.5 m/s)``, as the estimator defines it."""

STATIC_WINDOW_S = 0.5
"""Every scenario rolls without torque for its first 0.5 s: the static-load check's window."""

# State indices of vehicle_dynamics_mb (0-based; its comments number them from 1).
X_POSITION = 0
X_SPEED = 3
X_PITCH = 8
X_HEAVE = 11
"""Vertical position of the sprung mass's CG [m], down positive."""
X_Z_FRONT = 16
"""Vertical position of the front unsprung mass = its tires' deflection [m], down positive."""
X_Z_REAR = 21
X_OMEGA = (23, 24, 25, 26)
"""Wheel speeds, front left, front right, rear left, rear right [rad/s]."""
HELD_STATES = (1, 2, 4, 5, 6, 7, 10, 13, 14, 15, 18, 19, 20, 27, 28)
"""y position, steering angle, yaw, yaw rate, roll and roll rate of the sprung mass and of both
unsprung masses, the three lateral velocities and the two lateral joint deflections."""

ENGINE_FULL_TORQUE_RPM = 6000.0
ENGINE_CUT_RPM = 6500.0
"""The virtual engine's rev limiter fades the torque linearly to zero between these speeds."""

SHIFT_CUT_S = 0.1
"""Around a gear change the torque ramps to zero over this long and back as long after it."""

DRY = 'dry'


@dataclass(frozen=True, slots=True)
class Surface:
    """A road surface: the Magic Formula's peak friction on it.

    Attributes:
        name: ``dry``, ``wet``, ``snow`` or ``ice``.
        friction_coefficient: Peak mu, the model's ``p_dx1`` on it; None for the parameter
            set's own (dry) value.
    """

    name: str
    friction_coefficient: float | None = None


SURFACES = {
    'dry': Surface('dry'),
    'wet': Surface('wet', 0.5),
    'snow': Surface('snow', 0.3),
    'ice': Surface('ice', 0.1),
}


@dataclass(frozen=True, slots=True)
class Car:
    """A CommonRoad parameter set with the virtual gearbox that turns engine into wheel torque.

    Attributes:
        key: Short name used in file comments.
        title: What the parameter set says the car is.
        parameter_set: CommonRoad vehicle id (``parameters_vehicle<N>``).
        gear_ratios: Transmission ratio of each forward gear.
        final_drive_ratio: Final drive ratio.
        reverse_ratio: Reverse ratio (for the parameter file only; no run reverses).
    """

    key: str
    title: str
    parameter_set: int
    gear_ratios: tuple[float, ...]
    final_drive_ratio: float
    reverse_ratio: float

    def model_parameters(self) -> Any:
        """The package's parameter object (``VehicleParameters``) of this car."""
        factories: dict[int, Callable[[], Any]] = {1: parameters_vehicle1,
                                                    2: parameters_vehicle2}
        return factories[self.parameter_set]()

    def overall_ratio(self, gear: int) -> float:
        """Engine speed over wheel speed (and wheel torque over engine torque) in ``gear``."""
        return self.gear_ratios[gear - 1] * self.final_drive_ratio


BMW_320I = Car(key='bmw_320i', title='BMW 320i (CommonRoad parameters_vehicle2), rear drive',
               parameter_set=2, gear_ratios=(4.23, 2.52, 1.66, 1.22, 1.0),
               final_drive_ratio=3.45, reverse_ratio=4.04)
FORD_ESCORT = Car(key='ford_escort',
                  title='Ford Escort (CommonRoad parameters_vehicle1), front drive',
                  parameter_set=1, gear_ratios=(3.15, 1.91, 1.28, 0.95, 0.76),
                  final_drive_ratio=4.06, reverse_ratio=3.62)


@dataclass(frozen=True, slots=True)
class Scenario:
    """One straight-line run.

    Attributes:
        name: File stem of the bag.
        summary: One line for the README.
        car: The vehicle.
        initial_speed_mps: Rolling speed at t = 0, suspension at its static equilibrium.
        duration_s: Length of the run.
        surfaces: ``(start_s, surface name)``, ascending, the first at 0.0: under all four
            wheels from that time on.
        gears: ``(time_s, gear)``, ascending, the first at 0.0; each change cuts the torque.
        torque: Driver's engine-torque demand, ``(time_s, N m)`` points, piecewise linear, held
            after the last. The rev limiter may deliver less; the bag records what is delivered.
        prior: Surface name whose friction the estimator's parameter file believes.
    """

    name: str
    summary: str
    car: Car
    initial_speed_mps: float
    duration_s: float
    surfaces: tuple[tuple[float, str], ...]
    gears: tuple[tuple[float, int], ...]
    torque: tuple[tuple[float, float], ...]
    prior: str = DRY


def _launch_torque(points: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
    """Zero torque over the static window, then ``points``."""
    return ((0.0, 0.0), (STATIC_WINDOW_S, 0.0), *points)


SCENARIOS: tuple[Scenario, ...] = (
    Scenario(
        name='rwd_dry_grip_launch',
        summary='150 N m launch in 1st, 2nd at 3.0 s: the rear tires grip throughout '
                '(no wheelspin, the Gillespie load-transfer check)',
        car=BMW_320I, initial_speed_mps=1.0, duration_s=5.0,
        surfaces=((0.0, 'dry'),), gears=((0.0, 1), (3.0, 2)),
        torque=_launch_torque(((0.6, 150.0),))),
    Scenario(
        name='rwd_dry_spin_launch',
        summary='240 N m launch in 1st: the rear wheels spin up to the rev limiter; the driver '
                'lifts to 80 N m at 1.3 s, the tires hook up, 160 N m from 1.8 s, 2nd at 3.0 s',
        car=BMW_320I, initial_speed_mps=1.0, duration_s=5.0,
        surfaces=((0.0, 'dry'),), gears=((0.0, 1), (3.0, 2)),
        torque=_launch_torque(((0.6, 240.0), (1.3, 240.0), (1.4, 80.0), (1.8, 80.0),
                               (1.9, 160.0)))),
    Scenario(
        name='rwd_dry_to_wet',
        summary='2nd gear from 8 m/s, 150 N m (3.3 m/s^2) on dry; wet (mu 0.5) from 2.0 s '
                'with the torque 1.3x the new limit: the rear wheels spin to the rev limiter; '
                'the driver lifts to 55 N m at 3.5 s, 80 N m (grip) from 4.5 s',
        car=BMW_320I, initial_speed_mps=8.0, duration_s=6.0,
        surfaces=((0.0, 'dry'), (2.0, 'wet')), gears=((0.0, 2),),
        torque=_launch_torque(((0.6, 150.0), (3.5, 150.0), (3.7, 55.0), (4.5, 55.0),
                               (4.7, 80.0)))),
    Scenario(
        name='rwd_dry_to_snow',
        summary='as rwd_dry_to_wet onto snow (mu 0.3) at 2.0 s: 150 N m is 2.2x the new '
                'limit; lift to 10 N m at 3.5 s, 45 N m (grip) from 4.5 s',
        car=BMW_320I, initial_speed_mps=8.0, duration_s=6.0,
        surfaces=((0.0, 'dry'), (2.0, 'snow')), gears=((0.0, 2),),
        torque=_launch_torque(((0.6, 150.0), (3.5, 150.0), (3.6, 10.0), (4.5, 10.0),
                               (4.7, 45.0)))),
    Scenario(
        name='rwd_dry_to_ice',
        summary='as rwd_dry_to_wet onto ice (mu 0.1) at 2.0 s: 150 N m is 6.5x the new limit; '
                'the driver lifts off at 3.5 s, the wheels take 1.3 s to slow down on the ice; '
                '12 N m (grip) from 5.2 s',
        car=BMW_320I, initial_speed_mps=8.0, duration_s=7.0,
        surfaces=((0.0, 'dry'), (2.0, 'ice')), gears=((0.0, 2),),
        torque=_launch_torque(((0.6, 150.0), (3.5, 150.0), (3.6, 0.0), (5.0, 0.0),
                               (5.2, 12.0)))),
    Scenario(
        name='rwd_snow_to_dry',
        summary='2nd gear from 8 m/s on snow, 75 N m (1.3x the snow limit): the rear wheels '
                'spin; dry from 2.5 s: they hook up; 150 N m from 4.0 s, within the dry limit',
        car=BMW_320I, initial_speed_mps=8.0, duration_s=6.0,
        surfaces=((0.0, 'snow'), (2.5, 'dry')), gears=((0.0, 2),),
        torque=_launch_torque(((0.6, 75.0), (4.0, 75.0), (4.3, 150.0)))),
    Scenario(
        name='rwd_ice_to_dry',
        summary='2nd gear from 8 m/s on ice, 40 N m (2x the ice limit): the rear wheels spin '
                'to the rev limiter; dry from 2.5 s: they hook up; 150 N m from 4.0 s',
        car=BMW_320I, initial_speed_mps=8.0, duration_s=6.0,
        surfaces=((0.0, 'ice'), (2.5, 'dry')), gears=((0.0, 2),),
        torque=_launch_torque(((0.6, 40.0), (4.0, 40.0), (4.3, 150.0)))),
    Scenario(
        name='rwd_ice_launch',
        summary='25 N m launch in 1st on ice (2.2x the limit): the rear wheels spin to the '
                'rev limiter; the driver lifts off at 3.0 s, 9 N m (grip) from 4.6 s',
        car=BMW_320I, initial_speed_mps=1.0, duration_s=6.5,
        surfaces=((0.0, 'ice'),), gears=((0.0, 1),),
        torque=_launch_torque(((0.6, 25.0), (3.0, 25.0), (3.1, 0.0), (4.4, 0.0),
                               (4.6, 9.0)))),
    Scenario(
        name='fwd_ice_launch',
        summary='front drive: 35 N m launch in 1st on ice (1.8x the limit): the front wheels '
                'spin to the rev limiter; the driver lifts off at 3.0 s, 14 N m (grip) from '
                '4.5 s',
        car=FORD_ESCORT, initial_speed_mps=1.0, duration_s=6.5,
        surfaces=((0.0, 'ice'),), gears=((0.0, 1),),
        torque=_launch_torque(((0.6, 35.0), (3.0, 35.0), (3.1, 0.0), (4.3, 0.0),
                               (4.5, 14.0)))),
    Scenario(
        name='rwd_wet_3rd_gear_step',
        summary='3rd gear at 17 m/s on wet (mu 0.5): 40 N m cruise, a step to 250 N m at '
                '1.0 s (1.5x the limit) spins the rear wheels at speed; lift to 60 N m at '
                '2.5 s, 110 N m (grip) from 3.5 s',
        car=BMW_320I, initial_speed_mps=17.0, duration_s=5.5,
        surfaces=((0.0, 'wet'),), gears=((0.0, 3),),
        torque=_launch_torque(((0.6, 40.0), (1.0, 40.0), (1.05, 250.0), (2.5, 250.0),
                               (2.7, 60.0), (3.5, 60.0), (3.7, 110.0)))),
)
SCENARIOS_BY_NAME = {scenario.name: scenario for scenario in SCENARIOS}


def _interpolate(points: Sequence[tuple[float, float]], time_s: float) -> float:
    """Piecewise-linear value at ``time_s`` through ``points``, held at both ends."""
    times = [point[0] for point in points]
    index = bisect.bisect_right(times, time_s)
    if index == 0:
        return points[0][1]
    if index == len(points):
        return points[-1][1]
    (t0, y0), (t1, y1) = points[index - 1], points[index]
    return y0 + (y1 - y0) * (time_s - t0) / (t1 - t0)


def _step_index(time_s: float) -> int:
    """The integration step at which an event at ``time_s`` takes effect."""
    return round(time_s / STEP_S)


def surface_friction(model: Any, surface: Surface) -> float:
    """Peak friction coefficient of ``surface`` for the parameter set ``model``."""
    if surface.friction_coefficient is None:
        return float(model.tire.p_dx1)
    return surface.friction_coefficient


def on_surface(model: Any, surface: Surface) -> Any:
    """A copy of the parameter set ``model`` whose tire is on ``surface``.

    The Magic Formula's peak factor is ``D_x = p_dx1 F_z``: ``p_dx1`` is the peak friction
    coefficient. The slip stiffness ``p_kx1`` falls with the square root of the friction ratio,
    so that the slip of the peak falls from about 0.15 on dry to 0.10 on wet, 0.08 on snow and
    0.04 on ice, the trend of Burckhardt's fitted curves (0.17, 0.13, 0.06, 0.03).
    """
    dry = float(model.tire.p_dx1)
    mu = surface_friction(model, surface)
    tire = replace(model.tire, p_dx1=mu, p_kx1=model.tire.p_kx1 * math.sqrt(mu / dry))
    return replace(model, tire=tire)


def peak_slip(model: Any, surface: Surface, load_n: float) -> float:
    """Slip ratio at which the model's tire on ``surface`` passes its largest force."""
    tire = on_surface(model, surface).tire

    def force(slip: float) -> float:
        # The package's slip is (u - omega R) / u, negative under drive.
        return float(formula_longitudinal(-slip, 0.0, load_n, tire))

    low, high = 0.0, 1.0
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(100):
        a = high - golden * (high - low)
        b = low + golden * (high - low)
        if force(a) < force(b):
            low = a
        else:
            high = b
    return 0.5 * (low + high)


def static_axle_loads_n(model: Any) -> tuple[float, float]:
    """Front and rear axle loads at rest [N], as the model's suspension preload sets them."""
    wheelbase = model.a + model.b
    front = model.m_s * MODEL_GRAVITY_MPS2 * model.b / wheelbase + model.m_uf * MODEL_GRAVITY_MPS2
    rear = model.m_s * MODEL_GRAVITY_MPS2 * model.a / wheelbase + model.m_ur * MODEL_GRAVITY_MPS2
    return front, rear


def initial_state(model: Any, speed_mps: float) -> list[float]:
    """Rolling straight at ``speed_mps`` with tires, springs and pitch at static equilibrium."""
    state = [0.0] * 29
    front, rear = static_axle_loads_n(model)
    state[X_SPEED] = speed_mps
    state[X_Z_FRONT] = front / (2.0 * model.K_zt)
    state[X_Z_REAR] = rear / (2.0 * model.K_zt)
    # Springs at their preload length: z_s - a theta = z_front, z_s + b theta = z_rear.
    state[X_PITCH] = (state[X_Z_REAR] - state[X_Z_FRONT]) / (model.a + model.b)
    state[X_HEAVE] = state[X_Z_FRONT] + model.a * state[X_PITCH]
    for index in X_OMEGA:
        state[index] = speed_mps / model.R_w
    return state


def derivatives(model: Any, state: Sequence[float],
                wheel_torques_nm: Sequence[float]) -> list[float]:
    """d(state)/dt of the package's model, straight line, with the wheel torques applied."""
    rates: list[float] = vehicle_dynamics_mb(list(state), [0.0, 0.0], model)
    for index in HELD_STATES:
        rates[index] = 0.0
    for index, torque in zip(X_OMEGA, wheel_torques_nm, strict=True):
        rates[index] += torque / model.I_y_w
    return rates


def rk4_step(model: Any, state: list[float], wheel_torques_nm: Sequence[float],
             step_s: float) -> list[float]:
    """One classic Runge-Kutta step with the torques held over it."""
    k1 = derivatives(model, state, wheel_torques_nm)
    k2 = derivatives(model, [x + 0.5 * step_s * k for x, k in zip(state, k1, strict=True)],
                     wheel_torques_nm)
    k3 = derivatives(model, [x + 0.5 * step_s * k for x, k in zip(state, k2, strict=True)],
                     wheel_torques_nm)
    k4 = derivatives(model, [x + step_s * k for x, k in zip(state, k3, strict=True)],
                     wheel_torques_nm)
    sixth = step_s / 6.0
    return [x + sixth * (a + 2.0 * b + 2.0 * c + d)
            for x, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True)]


@dataclass(frozen=True, slots=True)
class Sample:
    """The model at one 100 Hz tick.

    Attributes:
        index: Sample number; its time is ``index * SAMPLE_PERIOD_S``.
        engine_torque_nm: Torque the engine delivers now (after the rev limiter).
        gear: Engaged gear.
        wheel_speeds_radps: Wheel speeds, front left .. rear right.
        loads_n: Tire normal loads F_z [N].
        forces_n: Longitudinal ground forces F_x [N], positive forward.
        speed_mps: Vehicle speed.
        accel_mps2: dv/dt.
        position_m: Distance travelled.
        pitch_rad: Sprung-mass pitch angle (the model's sign).
        surface: Name of the surface under the wheels.
        friction_coefficient: True peak mu under the wheels.
        slip_ratio: ``(omega R - v) / max(|v|, 0.5)`` per wheel.
        model_slip: The model's own ``(omega R - v) / v`` per wheel.
    """

    index: int
    engine_torque_nm: float
    gear: int
    wheel_speeds_radps: tuple[float, float, float, float]
    loads_n: tuple[float, float, float, float]
    forces_n: tuple[float, float, float, float]
    speed_mps: float
    accel_mps2: float
    position_m: float
    pitch_rad: float
    surface: str
    friction_coefficient: float
    slip_ratio: tuple[float, float, float, float]
    model_slip: tuple[float, float, float, float]

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return self.index * SAMPLE_PERIOD_S


def _quad(values: Sequence[float]) -> tuple[float, float, float, float]:
    return (values[0], values[1], values[2], values[3])


@dataclass(slots=True)
class Simulation:
    """Runs one :class:`Scenario` through the package's model.

    Attributes:
        scenario: The run.
        model: The package's parameter set of the car (dry tire).
        front_share: Share of the engine torque on the front wheels, the set's ``T_se``.
    """

    scenario: Scenario
    model: Any = field(init=False)
    front_share: float = field(init=False)
    _on_surface: dict[str, Any] = field(init=False)

    def __post_init__(self) -> None:
        """Build the parameter set of each surface the run uses."""
        self.model = self.scenario.car.model_parameters()
        self.front_share = float(self.model.T_se)
        self._on_surface = {name: on_surface(self.model, SURFACES[name])
                            for _, name in self.scenario.surfaces}

    @property
    def driven(self) -> tuple[bool, bool, bool, bool]:
        """Which wheels the engine drives, front left .. rear right."""
        front = self.front_share > 0.0
        rear = self.front_share < 1.0
        return (front, front, rear, rear)

    def _surface(self, step: int) -> str:
        name = self.scenario.surfaces[0][1]
        for start_s, surface in self.scenario.surfaces:
            if step >= _step_index(start_s):
                name = surface
        return name

    def _gear(self, step: int) -> int:
        gear = self.scenario.gears[0][1]
        for start_s, engaged in self.scenario.gears:
            if step >= _step_index(start_s):
                gear = engaged
        return gear

    def _shift_factor(self, time_s: float) -> float:
        factor = 1.0
        for shift_s, _ in self.scenario.gears[1:]:
            distance = abs(time_s - shift_s)
            if distance < SHIFT_CUT_S:
                factor = min(factor, distance / SHIFT_CUT_S)
        return factor

    def engine_speed_rpm(self, state: Sequence[float], gear: int) -> float:
        """Engine speed from the mean driven wheel speed [rpm]."""
        speeds = [state[index] for index, driven in zip(X_OMEGA, self.driven, strict=True)
                  if driven]
        wheel = sum(speeds) / len(speeds)
        return wheel * self.scenario.car.overall_ratio(gear) * 60.0 / (2.0 * math.pi)

    def engine_torque_nm(self, step: int, state: Sequence[float]) -> float:
        """What the engine delivers at ``step``: the demand through shift cuts and rev limiter."""
        time_s = step * STEP_S
        demand = _interpolate(self.scenario.torque, time_s) * self._shift_factor(time_s)
        rpm = self.engine_speed_rpm(state, self._gear(step))
        limiter = (ENGINE_CUT_RPM - rpm) / (ENGINE_CUT_RPM - ENGINE_FULL_TORQUE_RPM)
        return demand * min(1.0, max(0.0, limiter))

    def wheel_torques_nm(self, engine_torque_nm: float,
                         gear: int) -> tuple[float, float, float, float]:
        """Engine torque through the gearbox, split by ``T_se``, equal within each axle."""
        total = engine_torque_nm * self.scenario.car.overall_ratio(gear)
        front = 0.5 * self.front_share * total
        rear = 0.5 * (1.0 - self.front_share) * total
        return (front, front, rear, rear)

    def sample(self, index: int, state: Sequence[float], engine_torque_nm: float,
               gear: int, surface: str) -> Sample:
        """The truth at a sample from the model's state and its own equations."""
        model = self._on_surface[surface]
        rates = vehicle_dynamics_mb(list(state), [0.0, 0.0], model)
        # Wheel equation I dw/dt = T - R_w F_x with T = 0 here: F_x = -I dw/dt / R_w.
        forces = _quad([-rates[i] * model.I_y_w / model.R_w for i in X_OMEGA])
        # F_z = K_zt (tire deflection), the model's formula with its roll angles at zero.
        front_load = model.K_zt * state[X_Z_FRONT]
        rear_load = model.K_zt * state[X_Z_REAR]
        speed = state[X_SPEED]
        speeds = _quad([state[i] for i in X_OMEGA])
        floor = max(abs(speed), SLIP_SPEED_FLOOR_MPS)
        return Sample(
            index=index, engine_torque_nm=engine_torque_nm, gear=gear,
            wheel_speeds_radps=speeds, loads_n=(front_load, front_load, rear_load, rear_load),
            forces_n=forces, speed_mps=speed, accel_mps2=rates[X_SPEED],
            position_m=state[X_POSITION], pitch_rad=state[X_PITCH], surface=surface,
            friction_coefficient=surface_friction(self.model, SURFACES[surface]),
            slip_ratio=_quad([(w * model.R_w - speed) / floor for w in speeds]),
            model_slip=_quad([(w * model.R_w - speed) / speed for w in speeds]))

    def run(self, duration_s: float | None = None) -> Iterator[Sample]:
        """Samples from t = 0 to the end of the run (or ``duration_s``), 100 Hz."""
        duration = self.scenario.duration_s if duration_s is None else duration_s
        samples = round(duration / SAMPLE_PERIOD_S)
        state = initial_state(self.model, self.scenario.initial_speed_mps)
        step = 0
        for index in range(samples + 1):
            surface, gear = self._surface(step), self._gear(step)
            torque = self.engine_torque_nm(step, state)
            yield self.sample(index, state, torque, gear, surface)
            if index == samples:
                return
            for _ in range(STEPS_PER_SAMPLE):
                surface, gear = self._surface(step), self._gear(step)
                torque = self.engine_torque_nm(step, state)
                state = rk4_step(self._on_surface[surface], state,
                                 self.wheel_torques_nm(torque, gear), STEP_S)
                step += 1


# --- Bags -------------------------------------------------------------------------------------

MESSAGE_PACKAGE = 'tract_estimator_msgs'
TOPIC_TYPES = {
    '/engine_torque': 'EngineTorque',
    '/gear': 'GearState',
    '/wheel_speeds': 'WheelSpeeds',
    '/truth/wheel_loads': 'WheelLoads',
    '/truth/tire_forces': 'WheelLoads',
    '/truth/traction_state': 'TractionState',
}
"""Topic -> message type (of ``tract_estimator_msgs``) of every bag, root namespace."""

_SEPARATOR = '=' * 80 + '\n'


def _installed_msg(package: str, type_short: str) -> str:
    path = Path(sys.prefix) / 'share' / package / 'msg' / f'{type_short}.msg'
    return path.read_text(encoding='utf-8')


def schema_text(type_short: str) -> str:
    """The ``ros2msg`` definition of a ``tract_estimator_msgs`` type, as rosbag2 writes it.

    The type's ``.msg``, then ``std_msgs/Header`` and ``builtin_interfaces/Time`` after a line of
    80 ``=`` and a ``MSG:`` line each, read from the interface packages installed in this
    Python environment (``make setup`` builds ``msg_defs/`` into it).
    """
    text = _installed_msg(MESSAGE_PACKAGE, type_short)
    for package, dependency in (('std_msgs', 'Header'), ('builtin_interfaces', 'Time')):
        text += f'\n{_SEPARATOR}MSG: {package}/{dependency}\n'
        text += _installed_msg(package, dependency)
    return text


def _header(stamp_ns: int) -> dict[str, Any]:
    return {'stamp': {'sec': stamp_ns // 1_000_000_000, 'nanosec': stamp_ns % 1_000_000_000},
            'frame_id': FRAME_ID}


def _wheels(stamp_ns: int, values: Sequence[float]) -> dict[str, Any]:
    names = ('front_left', 'front_right', 'rear_left', 'rear_right')
    return {'header': _header(stamp_ns), **dict(zip(names, values, strict=True))}


def traction_truth(simulation: Simulation, sample: Sample) -> dict[str, float]:
    """Drive force, traction limit and margin of the driven wheels from the truth.

    The limit is what an open differential lets the driven tires pass at the true peak mu and
    their current loads: per driven axle ``2 mu min(F_z left, F_z right)``, summed.
    """
    driven = simulation.driven
    drive = sum(force for force, on in zip(sample.forces_n, driven, strict=True) if on)
    limit = 0.0
    for left, right in ((0, 1), (2, 3)):
        if driven[left]:
            limit += 2.0 * sample.friction_coefficient * min(sample.loads_n[left],
                                                              sample.loads_n[right])
    return {'drive_force_n': drive, 'traction_limit_n': limit,
            'margin': 1.0 - drive / limit if limit > 0.0 else 1.0}


def write_bag(simulation: Simulation, path: Path, samples: Sequence[Sample]) -> int:
    """Write the samples as an MCAP bag; returns the number of messages."""
    count = 0
    sequences = dict.fromkeys(TOPIC_TYPES, 0)
    with atomic_output(path) as temp, temp.open('wb') as stream:
        writer = Writer(stream, compression=CompressionType.NONE)
        schemas = {type_short: writer.register_msgdef(f'{MESSAGE_PACKAGE}/msg/{type_short}',
                                                      schema_text(type_short))
                   for type_short in dict.fromkeys(TOPIC_TYPES.values())}

        def write(topic: str, stamp_ns: int, delay_ns: int, message: dict[str, Any]) -> None:
            nonlocal count
            log_ns = stamp_ns + delay_ns
            writer.write_message(topic, schemas[TOPIC_TYPES[topic]], message, log_time=log_ns,
                                 publish_time=log_ns, sequence=sequences[topic])
            sequences[topic] += 1
            count += 1

        last_gear: int | None = None
        for sample in samples:
            stamp = EPOCH_NS + sample.index * round(SAMPLE_PERIOD_S * 1e9)
            write('/engine_torque', stamp, DELAY_NS['engine_torque'],
                  {'header': _header(stamp), 'torque_nm': sample.engine_torque_nm})
            if sample.gear != last_gear or sample.index % GEAR_PERIOD_SAMPLES == 0:
                write('/gear', stamp, DELAY_NS['gear'],
                      {'header': _header(stamp), 'gear': sample.gear})
                last_gear = sample.gear
            delay = DELAY_NS['wheel_speeds']
            write('/wheel_speeds', stamp, delay, _wheels(stamp, sample.wheel_speeds_radps))
            write('/truth/wheel_loads', stamp, delay, _wheels(stamp, sample.loads_n))
            write('/truth/tire_forces', stamp, delay, _wheels(stamp, sample.forces_n))
            write('/truth/traction_state', stamp, delay, {
                'header': _header(stamp), **traction_truth(simulation, sample),
                'speed_mps': sample.speed_mps, 'accel_mps2': sample.accel_mps2,
                'friction_coefficient': sample.friction_coefficient,
                'slip_ratio': list(sample.slip_ratio), 'status': 0})
        writer.finish()
    return count


# --- Parameter file ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class EstimatorVehicle:
    """The car as the estimator's parameter file describes it, derived from the parameter set.

    Attributes:
        mass_kg: ``m`` (= ``m_s + m_uf + m_ur``).
        wheelbase_m: ``a + b`` (the package's a and b are the sprung mass's CG to the axles).
        cg_to_front_axle_m: Gillespie's b of the whole car, from the static axle loads:
            ``L W_r / W`` with ``W_r = m_s g a / L + m_ur g``.
        cg_height_m: ``h_s - z_s``, the sprung mass's CG above the ground at rest on its
            deflected tires (``z_s`` is its static heave, down positive): the model applies
            every tire force at the ground to the sprung mass's pitch equation, at that lever
            arm, so its steady load transfer is ``m a_x (h_s - z_s) / L``.
        track_front_m: ``T_f``.
        track_rear_m: ``T_r``.
        tire_radius_m: ``R_w``, the rolling radius of its slip and torque equations.
        roll_stiffness_front_nm_per_rad: ``K_sf T_f^2 / 2 + K_tsf``: the two springs at half
            the track plus the auxiliary torsion stiffness (tires in series left out).
        roll_stiffness_rear_nm_per_rad: ``K_sr T_r^2 / 2 + K_tsr``.
        wheel_inertia_kgm2: ``I_y_w``.
        pitch_frequency_hz: The sprung mass's pitch mode, ``sqrt(K_theta / I_y_s) / (2 pi)``
            with ``K_theta = 2 k_f a^2 + 2 k_r b^2`` and ``k`` each wheel's spring in series
            with its tire (``K_s K_zt / (K_s + K_zt)``).
        pitch_damping_ratio: ``C_theta / (2 sqrt(K_theta I_y_s))`` with the dampers'
            ``C_theta = 2 K_sdf a^2 + 2 K_sdr b^2``.
        layout: ``rwd`` when ``T_se`` is 0, ``fwd`` when it is 1.
        friction_dry: ``p_dx1``, the tire's dry peak mu.
    """

    mass_kg: float
    wheelbase_m: float
    cg_to_front_axle_m: float
    cg_height_m: float
    track_front_m: float
    track_rear_m: float
    tire_radius_m: float
    roll_stiffness_front_nm_per_rad: float
    roll_stiffness_rear_nm_per_rad: float
    wheel_inertia_kgm2: float
    pitch_frequency_hz: float
    pitch_damping_ratio: float
    layout: str
    friction_dry: float

    @classmethod
    def from_model(cls, model: Any) -> EstimatorVehicle:
        """Derive the estimator's description from a CommonRoad parameter set."""
        wheelbase = model.a + model.b
        front, rear = static_axle_loads_n(model)
        if model.T_se not in (0, 1):
            raise ValueError(f'T_se = {model.T_se}: only rear (0) or front (1) drive')
        spring_front = model.K_sf * model.K_zt / (model.K_sf + model.K_zt)
        spring_rear = model.K_sr * model.K_zt / (model.K_sr + model.K_zt)
        pitch_stiffness = 2.0 * (spring_front * model.a**2 + spring_rear * model.b**2)
        pitch_damping = 2.0 * (model.K_sdf * model.a**2 + model.K_sdr * model.b**2)
        return cls(
            mass_kg=model.m, wheelbase_m=wheelbase,
            cg_to_front_axle_m=wheelbase * rear / (front + rear),
            cg_height_m=model.h_s - initial_state(model, 0.0)[X_HEAVE],
            track_front_m=model.T_f, track_rear_m=model.T_r, tire_radius_m=model.R_w,
            roll_stiffness_front_nm_per_rad=model.K_sf * model.T_f**2 / 2.0 + model.K_tsf,
            roll_stiffness_rear_nm_per_rad=model.K_sr * model.T_r**2 / 2.0 + model.K_tsr,
            wheel_inertia_kgm2=model.I_y_w,
            pitch_frequency_hz=math.sqrt(pitch_stiffness / model.I_y_s) / (2.0 * math.pi),
            pitch_damping_ratio=pitch_damping / (2.0 * math.sqrt(pitch_stiffness
                                                                  * model.I_y_s)),
            layout='fwd' if model.T_se == 1 else 'rwd',
            friction_dry=float(model.tire.p_dx1))


def _number(value: float) -> str:
    return format(value, '.7g') if value != int(value) else f'{value:.1f}'


def _entry(indent: int, key: str, value: str, comment: str = '') -> str:
    """One ``key: value`` line, its comment (if any) from column 40."""
    line = f'{" " * indent}{key}: {value}'
    return f'{line:<39} # {comment}' if comment else line


def parameter_file(scenario: Scenario) -> str:
    """The ROS parameter file that describes the scenario's car and prior to the estimator."""
    car = scenario.car
    model = car.model_parameters()
    vehicle = EstimatorVehicle.from_model(model)
    prior = surface_friction(model, SURFACES[scenario.prior])
    ratios = ', '.join(_number(ratio) for ratio in car.gear_ratios)
    efficiencies = ', '.join('1.0' for _ in car.gear_ratios)
    lines = [
        f'# {car.title}: parameters for {scenario.name}.mcap.',
        '# Written by tools/independent_sim.py from the CommonRoad parameter set (see',
        "# bags/independent/README.md). The gearbox is virtual (the model has none): lossless,",
        '# without engine or driveshaft inertia. The model gives both wheels of an axle the same',
        '# torque and has no driveshaft roll reaction: independent axles, open differentials.',
        '/**:',
        '  ros__parameters:',
        '    vehicle:',
        _entry(6, 'mass_kg', _number(vehicle.mass_kg), 'm'),
        _entry(6, 'wheelbase_m', _number(vehicle.wheelbase_m), 'a + b'),
        _entry(6, 'cg_to_front_axle_m', _number(vehicle.cg_to_front_axle_m),
               'L W_r / W at rest'),
        _entry(6, 'cg_height_m', _number(vehicle.cg_height_m), 'h_s - static heave'),
        _entry(6, 'track_front_m', _number(vehicle.track_front_m), 'T_f'),
        _entry(6, 'track_rear_m', _number(vehicle.track_rear_m), 'T_r'),
        _entry(6, 'tire_radius_m', _number(vehicle.tire_radius_m), 'R_w'),
        _entry(6, 'roll_stiffness_front_nm_per_rad',
               _number(vehicle.roll_stiffness_front_nm_per_rad), 'K_sf T_f^2 / 2 + K_tsf'),
        _entry(6, 'roll_stiffness_rear_nm_per_rad',
               _number(vehicle.roll_stiffness_rear_nm_per_rad), 'K_sr T_r^2 / 2 + K_tsr'),
        _entry(6, 'wheel_inertia_kgm2', _number(vehicle.wheel_inertia_kgm2), 'I_y_w'),
        _entry(6, 'pitch_frequency_hz', _number(vehicle.pitch_frequency_hz),
               'sqrt(K_theta / I_y_s) / 2 pi'),
        _entry(6, 'pitch_damping_ratio', _number(vehicle.pitch_damping_ratio),
               'C_theta / 2 sqrt(K_theta I_y_s)'),
        '    drivetrain:',
        _entry(6, 'layout', vehicle.layout, f'T_se = {_number(float(model.T_se))}'),
        _entry(6, 'front_axle', 'independent'),
        _entry(6, 'rear_axle', 'independent'),
        _entry(6, 'front_differential', 'open'),
        _entry(6, 'rear_differential', 'open'),
        _entry(6, 'torque_bias_ratio', '1.0'),
        _entry(6, 'front_torque_fraction', '0.0'),
        _entry(6, 'gear_ratios', f'[{ratios}]'),
        _entry(6, 'gear_efficiencies', f'[{efficiencies}]'),
        _entry(6, 'reverse_ratio', _number(car.reverse_ratio)),
        _entry(6, 'reverse_efficiency', '1.0'),
        _entry(6, 'final_drive_ratio', _number(car.final_drive_ratio)),
        _entry(6, 'engine_inertia_kgm2', '0.0'),
        _entry(6, 'driveshaft_inertia_kgm2', '0.0'),
        '    road:',
        _entry(6, 'friction_coefficient', _number(prior), f'the prior: {scenario.prior} (p_dx1)'
               if scenario.prior == DRY else f'the prior: {scenario.prior}'),
    ]
    return '\n'.join(lines) + '\n'


# --- Truth summary ----------------------------------------------------------------------------


def _round(value: float) -> float:
    return float(f'{value:.6g}')


def _intervals(flags: Sequence[bool], samples: Sequence[Sample]) -> list[list[float]]:
    """``[start_s, end_s]`` of each run of True flags (end = the last flagged sample)."""
    found: list[list[float]] = []
    start: float | None = None
    end = 0.0
    for flag, sample in zip(flags, samples, strict=True):
        if flag and start is None:
            start = sample.time_s
        if flag:
            end = sample.time_s
        elif start is not None:
            found.append([_round(start), _round(end)])
            start = None
    if start is not None:
        found.append([_round(start), _round(end)])
    return found


def truth_summary(simulation: Simulation, samples: Sequence[Sample]) -> dict[str, Any]:
    """Numbers of the run, from the truth, to write acceptance tests against.

    The driven wheels are *past the peak* while the model's slip ``(omega R - v) / v`` of one
    of them exceeds the slip at which the surface's tire curve peaks (``peak_slip``, at the
    static load). Keys: the files, vehicle and layout; ``duration_s`` and ``samples``;
    ``prior_friction_coefficient`` (what the parameter file believes); ``surfaces`` (start,
    name, true peak mu, peak slip); ``surface_changes`` (time, position and speed of the
    change, mu before and after, the first sample from then on past the new peak);
    ``first_past_peak_s`` and ``past_peak_intervals_s`` (``[first, last]`` sample of each run
    past the peak); ``torque_over_limit_intervals_s`` (engine torque through the gearbox over
    ``R_w`` above the true traction limit); ``max_slip_ratio`` and ``max_utilisation``
    (``F_x / (mu F_z)``) of the driven wheels; ``static_loads_n`` (mean over the first 0.5 s
    and the model's static loads); the final speed and distance.
    """
    scenario, model = simulation.scenario, simulation.model
    driven = simulation.driven
    driven_index = [index for index, on in enumerate(driven) if on]
    front_static, rear_static = static_axle_loads_n(model)
    driven_static = 0.5 * (front_static if driven[0] else rear_static)
    peaks = {name: _round(peak_slip(model, SURFACES[name], driven_static))
             for name in dict.fromkeys(name for _, name in scenario.surfaces)}
    past_peak = [max(sample.model_slip[i] for i in driven_index) > peaks[sample.surface]
                 for sample in samples]
    changes = []
    for (_, before), (start_s, after) in itertools.pairwise(scenario.surfaces):
        index = round(start_s / SAMPLE_PERIOD_S)
        if index >= len(samples):
            continue
        first_past = next((sample.time_s for sample, past in zip(samples, past_peak, strict=True)
                           if sample.index >= index and past), None)
        changes.append({
            'time_s': start_s,
            'position_m': _round(samples[index].position_m),
            'speed_mps': _round(samples[index].speed_mps),
            'from': before, 'to': after,
            'mu_before': _round(surface_friction(model, SURFACES[before])),
            'mu_after': _round(surface_friction(model, SURFACES[after])),
            'first_past_peak_s': None if first_past is None else _round(first_past),
        })
    utilisation = [max(sample.forces_n[i] / (sample.friction_coefficient * sample.loads_n[i])
                       for i in driven_index) for sample in samples]
    radius = float(model.R_w)
    over_limit = [sample.engine_torque_nm * scenario.car.overall_ratio(sample.gear) / radius
                  > traction_truth(simulation, sample)['traction_limit_n'] for sample in samples]
    static = [sample for sample in samples if sample.time_s < STATIC_WINDOW_S]
    return {
        'bag': f'{scenario.name}.mcap',
        'parameters': f'{scenario.name}.yaml',
        'vehicle': scenario.car.title,
        'layout': EstimatorVehicle.from_model(model).layout,
        'duration_s': _round(samples[-1].time_s),
        'samples': len(samples),
        'prior_friction_coefficient': _round(surface_friction(model, SURFACES[scenario.prior])),
        'surfaces': [{'from_s': start_s, 'surface': name,
                      'friction_coefficient': _round(surface_friction(model, SURFACES[name])),
                      'peak_slip': peaks[name]}
                     for start_s, name in scenario.surfaces],
        'surface_changes': changes,
        'first_past_peak_s': next((_round(sample.time_s) for sample, past
                                   in zip(samples, past_peak, strict=True) if past), None),
        'past_peak_intervals_s': _intervals(past_peak, samples),
        'torque_over_limit_intervals_s': _intervals(over_limit, samples),
        'max_slip_ratio': _round(max(max(sample.slip_ratio[i] for i in driven_index)
                                     for sample in samples)),
        'max_utilisation': _round(max(utilisation)),
        'static_loads_n': {
            'true': [_round(sum(sample.loads_n[i] for sample in static) / len(static))
                     for i in range(4)],
            'expected': [_round(0.5 * front_static)] * 2 + [_round(0.5 * rear_static)] * 2,
        },
        'final_speed_mps': _round(samples[-1].speed_mps),
        'final_position_m': _round(samples[-1].position_m),
    }


# --- Reading the bags back and checking the physics ------------------------------------------


@dataclass(frozen=True, slots=True)
class BagTruth:
    """The inputs and truth of one bag, per wheel-speed sample (the arrays share their index).

    Attributes:
        times_s: Stamp minus the epoch [s].
        engine_torque_nm: Torque of the same stamp.
        wheel_speeds_radps: Wheel speeds.
        loads_n: True F_z per wheel.
        forces_n: True F_x per wheel.
        drive_force_n: Sum of the driven wheels' F_x.
        traction_limit_n: What the driven tires could pass at the true mu.
        speed_mps: True speed.
        accel_mps2: True acceleration.
        friction_coefficient: True peak mu under the driven wheels.
        slip_ratio: True slip per wheel.
        gears: ``(time_s, gear)`` of every gear message.
        types: Topic -> schema name.
    """

    times_s: list[float]
    engine_torque_nm: list[float]
    wheel_speeds_radps: list[tuple[float, float, float, float]]
    loads_n: list[tuple[float, float, float, float]]
    forces_n: list[tuple[float, float, float, float]]
    drive_force_n: list[float]
    traction_limit_n: list[float]
    speed_mps: list[float]
    accel_mps2: list[float]
    friction_coefficient: list[float]
    slip_ratio: list[tuple[float, float, float, float]]
    gears: list[tuple[float, int]]
    types: dict[str, str]


def _wheel_tuple(message: Any) -> tuple[float, float, float, float]:
    return (message.front_left, message.front_right, message.rear_left, message.rear_right)


def read_truth(path: Path) -> BagTruth:
    """Read a bag written here with ``mcap``'s reader and ``mcap_ros2``'s decoder."""
    from mcap.reader import make_reader  # only the checks read bags
    from mcap_ros2.decoder import DecoderFactory

    by_topic: dict[str, dict[int, Any]] = {topic: {} for topic in TOPIC_TYPES}
    types: dict[str, str] = {}
    with path.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, _, message in reader.iter_decoded_messages():
            types[channel.topic] = schema.name if schema is not None else ''
            stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
            by_topic.setdefault(channel.topic, {})[stamp - EPOCH_NS] = message
    stamps = sorted(by_topic['/wheel_speeds'])
    state = [by_topic['/truth/traction_state'][stamp] for stamp in stamps]
    return BagTruth(
        times_s=[stamp / 1e9 for stamp in stamps],
        engine_torque_nm=[by_topic['/engine_torque'][stamp].torque_nm for stamp in stamps],
        wheel_speeds_radps=[_wheel_tuple(by_topic['/wheel_speeds'][stamp]) for stamp in stamps],
        loads_n=[_wheel_tuple(by_topic['/truth/wheel_loads'][stamp]) for stamp in stamps],
        forces_n=[_wheel_tuple(by_topic['/truth/tire_forces'][stamp]) for stamp in stamps],
        drive_force_n=[message.drive_force_n for message in state],
        traction_limit_n=[message.traction_limit_n for message in state],
        speed_mps=[message.speed_mps for message in state],
        accel_mps2=[message.accel_mps2 for message in state],
        friction_coefficient=[message.friction_coefficient for message in state],
        slip_ratio=[_quad(list(message.slip_ratio)) for message in state],
        gears=[(stamp / 1e9, message.gear) for stamp, message
               in sorted(by_topic['/gear'].items())],
        types=types,
    )


@dataclass(frozen=True, slots=True)
class PhysicsCheck:
    """The validation numbers of one bag.

    Attributes:
        name: Scenario.
        static_error_pct: Largest deviation of a mean static wheel load (first 0.5 s) from the
            estimator's ``W c / (2L)`` / ``W b / (2L)`` with the bag's parameter file [%].
        weight_error_pct: Largest deviation of the four loads' sum from ``m g`` [%].
        gillespie_error_pct: ``(RMS, max)`` of the true driven-axle load minus the estimator's
            quasi-static load with the true drive force, over the samples with gripping,
            driven tires after the static window [% of the true axle load]; None without any.
        settled_error_pct: The same over the gripping samples that are settled
            (:func:`settled_flags`).
        peak_utilisation: Largest ``F_x / (mu F_z)`` of a driven wheel.
        spin_utilisation: ``(min, max)`` of ``F_x / (mu F_z)`` of the driven wheels while their
            slip exceeds 0.5; None if they never spin that far.
    """

    name: str
    static_error_pct: float
    weight_error_pct: float
    gillespie_error_pct: tuple[float, float] | None
    settled_error_pct: tuple[float, float] | None
    peak_utilisation: float
    spin_utilisation: tuple[float, float] | None


SETTLE_S = 1.0
"""A sample is settled when the driver's demand, the gear and the surface have not changed for
this long: the body's pitch (about 1.4 Hz, damping ratio about 0.3) has died down."""


def settled_flags(scenario: Scenario, times_s: Sequence[float]) -> list[bool]:
    """Per sample, whether demand, gear and surface have been constant for :data:`SETTLE_S`."""
    unsettled = [(0.0, STATIC_WINDOW_S)]
    unsettled += [(time, time + SETTLE_S) for time, _ in scenario.surfaces[1:]]
    unsettled += [(time - SHIFT_CUT_S, time + SHIFT_CUT_S + SETTLE_S)
                  for time, _ in scenario.gears[1:]]
    unsettled += [(t0, t1 + SETTLE_S) for (t0, y0), (t1, y1)
                  in itertools.pairwise(scenario.torque) if y0 != y1]
    return [all(not start <= time < end for start, end in unsettled) for time in times_s]


def _rms_max_pct(errors: Sequence[float]) -> tuple[float, float] | None:
    if not errors:
        return None
    return (100.0 * math.sqrt(sum(error * error for error in errors) / len(errors)),
            100.0 * max(abs(error) for error in errors))


def check_physics(scenario: Scenario, out_dir: Path) -> PhysicsCheck:
    """Compare a written bag's truth with the estimator's own static and quasi-static loads."""
    from tract_estimator.config.params_file import load_params
    from tract_estimator.core import VehicleModel, wheel_loads

    truth = read_truth(out_dir / f'{scenario.name}.mcap')
    vehicle = VehicleModel.from_params(load_params(out_dir / f'{scenario.name}.yaml'))
    summary = json.loads((out_dir / f'{scenario.name}.truth.json').read_text(encoding='utf-8'))
    simulation = Simulation(scenario)
    driven = [index for index, on in enumerate(simulation.driven) if on]
    static = wheel_loads(vehicle, 0.0).as_tuple()
    window = [index for index, time in enumerate(truth.times_s) if time < STATIC_WINDOW_S]
    static_error = max(
        abs(sum(truth.loads_n[index][wheel] for index in window) / len(window)
            / static[wheel] - 1.0) for wheel in range(4))
    weight = simulation.model.m * MODEL_GRAVITY_MPS2
    weight_error = max(abs(sum(loads) / weight - 1.0) for loads in truth.loads_n)
    peaks = {surface['friction_coefficient']: surface['peak_slip']
             for surface in summary['surfaces']}
    settled = settled_flags(scenario, truth.times_s)
    errors, settled_errors = [], []
    for index, time in enumerate(truth.times_s):
        slips = [truth.slip_ratio[index][wheel] for wheel in driven]
        if (time < STATIC_WINDOW_S or truth.drive_force_n[index] <= 0.0
                or max(slips) > peaks[truth.friction_coefficient[index]]):
            continue
        expected = wheel_loads(vehicle, truth.drive_force_n[index],
                               speed_mps=truth.speed_mps[index]).as_tuple()
        true_axle = sum(truth.loads_n[index][wheel] for wheel in driven)
        error = (true_axle - sum(expected[wheel] for wheel in driven)) / true_axle
        errors.append(error)
        if settled[index]:
            settled_errors.append(error)
    utilisation = [[truth.forces_n[index][wheel]
                    / (truth.friction_coefficient[index] * truth.loads_n[index][wheel])
                    for wheel in driven] for index in range(len(truth.times_s))]
    spinning = [value for index, values in enumerate(utilisation) for value, wheel
                in zip(values, driven, strict=True) if truth.slip_ratio[index][wheel] > 0.5]
    return PhysicsCheck(
        name=scenario.name, static_error_pct=100.0 * static_error,
        weight_error_pct=100.0 * weight_error,
        gillespie_error_pct=_rms_max_pct(errors),
        settled_error_pct=_rms_max_pct(settled_errors),
        peak_utilisation=max(max(values) for values in utilisation),
        spin_utilisation=(min(spinning), max(spinning)) if spinning else None)


def _pair(values: tuple[float, float] | None, separator: str) -> str:
    return '-' if values is None else f'{values[0]:.2f}{separator}{values[1]:.2f}'


def _format_check(check: PhysicsCheck) -> str:
    return (f'| `{check.name}` | {check.static_error_pct:.3f} | {check.weight_error_pct:.2f} | '
            f'{_pair(check.gillespie_error_pct, " / ")} | '
            f'{_pair(check.settled_error_pct, " / ")} | {check.peak_utilisation:.3f} | '
            f'{_pair(check.spin_utilisation, " .. ")} |')


# --- Command line -----------------------------------------------------------------------------


def generate(scenario: Scenario, out_dir: Path, *, duration_s: float | None = None) -> Path:
    """Simulate ``scenario`` and write its bag, parameter file and truth summary.

    Args:
        scenario: The run.
        out_dir: Folder for ``<name>.mcap``, ``<name>.yaml`` and ``<name>.truth.json``.
        duration_s: Stop early (the bag is then the committed bag's beginning).

    Returns:
        The bag's path.
    """
    simulation = Simulation(scenario)
    samples = list(simulation.run(duration_s))
    out_dir.mkdir(parents=True, exist_ok=True)
    bag = out_dir / f'{scenario.name}.mcap'
    write_bag(simulation, bag, samples)
    with atomic_output(out_dir / f'{scenario.name}.yaml') as temp:
        temp.write_text(parameter_file(scenario), encoding='utf-8')
    summary = truth_summary(simulation, samples)
    with atomic_output(out_dir / f'{scenario.name}.truth.json') as temp:
        temp.write_text(json.dumps(summary, indent=2) + '\n', encoding='utf-8')
    return bag


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: generate the named scenarios (or all of them)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0] if __doc__ else None)
    parser.add_argument('names', nargs='*', metavar='NAME',
                        help=f'scenarios to generate: {", ".join(SCENARIOS_BY_NAME)}')
    parser.add_argument('--all', action='store_true', help='generate every scenario')
    parser.add_argument('--out-dir', type=Path, default=Path('bags/independent'),
                        help='output folder (default: bags/independent)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='stop each run after S seconds')
    parser.add_argument('--check', action='store_true',
                        help='do not simulate: check the physics of the bags in --out-dir and '
                             'print the README table')
    args = parser.parse_args(argv)
    unknown = [name for name in args.names if name not in SCENARIOS_BY_NAME]
    if unknown:
        parser.error(f'unknown scenario {", ".join(unknown)}; known: '
                     f'{", ".join(SCENARIOS_BY_NAME)}')
    chosen = list(SCENARIOS) if args.all else [SCENARIOS_BY_NAME[name] for name in args.names]
    if not chosen:
        parser.error('name a scenario or give --all')
    if args.check:
        print('| bag | static loads, max error [%] | sum of loads - m g, max [%] | '
              'driven axle vs quasi-static, gripping: RMS / max [%] | settled: RMS / max [%] '
              '| peak F_x/(mu F_z) | F_x/(mu F_z) at slip > 0.5 |')
        print('|---|---|---|---|---|---|---|')
        for scenario in chosen:
            print(_format_check(check_physics(scenario, args.out_dir)), flush=True)
        return 0
    for scenario in chosen:
        bag = generate(scenario, args.out_dir, duration_s=args.duration)
        print(f'{bag}  {bag.stat().st_size / 1024:.0f} KiB', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
