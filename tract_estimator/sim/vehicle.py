"""A longitudinal vehicle simulator: body, four wheels, driveline and differentials.

State: vehicle speed ``v``, distance ``x`` and the four wheel speeds ``omega_i``. Equations (all
wheels share the tire radius ``r`` and inertia ``I_w``):

* tire force ``F_i = mu_i F_z,i MF(k_i)`` with slip ``k_i = (omega_i r - v) / max(|v|, v_0)``
  (:mod:`tract_estimator.sim.tire`);
* normal loads ``F_z,i`` from the core's quasi-static load model,
  :func:`tract_estimator.core.loads.wheel_loads`, at the driven wheels' current ground force (the
  previous step's: a 1 ms lag) and with the body equation's road load. This is by design: the
  true loads follow exactly the physics the estimator assumes, so the simulated bags test the
  estimator's drive-force, slip and limit logic against a tire and driveline model, but do
  *not* check the load-transfer equations (eqs 2-14 .. 2-18b) independently; those are checked
  against the book's numbers in ``tests/core``;
* body ``M dv/dt = sum F_i - R(v)`` with the core's road load, rolling resistance faded in over
  the first 0.1 m/s so the car does not roll back at rest (the loads use the same faded value,
  so at rest they are the static ones, not the transfer of a deceleration by ``f_r W``);
* wheels ``I_w domega_i/dt + J w_i sum_j w_j domega_j/dt = w_i T_in - r F_i + T_lsd,i``. The
  engine and driveline turn at ``omega_e = N_tf sum_j w_j omega_j`` (eq 2-8a), so their inertia
  ``J = I_e N_tf^2 + I_d N_f^2`` couples the driven wheels (eq 2-9), and the torque
  ``T_in = eta_tf N_tf T_e`` reaches wheel ``i`` in the share ``w_i``: half the axle's drive
  share per wheel (an open differential gives both wheels the same torque; the centre
  differential of an AWD car splits by ``front_torque_fraction``);
* a locked differential constrains both wheels of its axle to one speed; a limited-slip one
  either holds them together while the internal torque that takes stays within its friction
  torque ``f = (|T_axle|/2)(TBR - 1)/(TBR + 1)``, or lets them slip with ``T_axle/2 + f`` on
  the slower wheel and ``T_axle/2 - f`` on the faster one (:func:`lsd_friction_torque`), so
  the wheel torques differ at most by the ratio TBR. ``T_axle`` is the torque that reaches the
  differential: the axle's share of ``T_in`` less what spins up the engine and driveline
  (the previous step's, a 1 ms lag). It re-locks when the wheels' speeds meet again;
* the engine torque is the driver's request times a rev-limiter factor that falls from 1 to 0
  over the last 300 rpm below 7000 rpm.

Integration is linearised backward Euler at a fixed step (1 kHz by default) over the reduced
coordinates the differential constraints leave; the tire slip stiffness makes the wheel modes
stiff at low speed, and the implicit step keeps them stable. Solving uses plain floats, so the
same inputs give the same bits on any IEEE machine.
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Iterator
from dataclasses import dataclass, field

from tract_estimator.core.driveline import wheel_torque_nm
from tract_estimator.core.limits import traction_limit
from tract_estimator.core.loads import wheel_loads
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import Layout, TractionParams
from tract_estimator.core.slip import DEFAULT_SLIP_SPEED_FLOOR_MPS
from tract_estimator.sim.scenarios import Scenario
from tract_estimator.sim.tire import MagicFormula, Tire

RPM = 2.0 * math.pi / 60.0
"""One revolution per minute in rad/s."""

_ROLLING_FADE_MPS = 0.1


@dataclass(frozen=True, slots=True)
class SensorNoise:
    """Optional Gaussian measurement noise, seeded, off unless given.

    Attributes:
        seed: Seed of the generator.
        wheel_speed_radps: Standard deviation added to each wheel speed [rad/s].
        torque_nm: Standard deviation added to the reported torque [N m].
    """

    seed: int = 0
    wheel_speed_radps: float = 0.0
    torque_nm: float = 0.0


@dataclass(frozen=True, slots=True)
class SimSettings:
    """How the simulator integrates and samples.

    Attributes:
        step_s: Internal integration step [s].
        output_period_s: Period of wheel speed, torque and truth samples [s].
        gear_period_s: Period of gear samples [s] (also sent on every change).
        slip_speed_floor_mps: Slip denominator floor v_0 of the tire model and of the true slip
            [m/s], the estimator's default so true and estimated slip compare.
        engine_speed_limit_radps: Rev limiter cut-off [rad/s].
        limiter_band_radps: Width of the limiter's fade below the cut-off [rad/s].
        tire: Force-curve shape, unless the scenario brings its own tire.
        noise: Measurement noise, None for exact measurements.
    """

    step_s: float = 0.001
    output_period_s: float = 0.01
    gear_period_s: float = 0.1
    slip_speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS
    engine_speed_limit_radps: float = 7000.0 * RPM
    limiter_band_radps: float = 300.0 * RPM
    tire: MagicFormula = field(default_factory=MagicFormula)
    noise: SensorNoise | None = None


@dataclass(frozen=True, slots=True)
class SimSample:
    """What the vehicle's sensors and the simulator's truth say at one output instant.

    Attributes:
        time_s: Simulated time [s] since the start.
        engine_torque_nm: Torque the engine delivers (the driver's request after shift cuts
            and the rev limiter), as its ECU reports it [N m].
        gear: Engaged gear.
        wheel_speeds_radps: Measured wheel speeds, front_left .. rear_right [rad/s].
        loads_n: True normal loads, front_left .. rear_right [N].
        drive_force_n: True ground force of the driven wheels [N].
        traction_limit_n: Core traction limit at the true friction under the driven wheels [N].
        speed_mps: True vehicle speed [m/s].
        accel_mps2: True body acceleration over the last step [m/s^2].
        distance_m: Distance travelled by the front axle [m].
        friction_coefficient: True friction under the driven wheels (the lower axle for AWD).
        slip_ratio: True slip ratios, front_left .. rear_right.
    """

    time_s: float
    engine_torque_nm: float
    gear: int
    wheel_speeds_radps: tuple[float, float, float, float]
    loads_n: tuple[float, float, float, float]
    drive_force_n: float
    traction_limit_n: float
    speed_mps: float
    accel_mps2: float
    distance_m: float
    friction_coefficient: float
    slip_ratio: tuple[float, float, float, float]


def _solve(matrix: list[list[float]], rhs: list[float]) -> list[float]:
    """Solve a small dense linear system by Gaussian elimination with partial pivoting."""
    size = len(rhs)
    a = [[*row, rhs[index]] for index, row in enumerate(matrix)]
    for column in range(size):
        pivot = max(range(column, size), key=lambda row: abs(a[row][column]))
        a[column], a[pivot] = a[pivot], a[column]
        head = a[column][column]
        for row in range(column + 1, size):
            factor = a[row][column] / head
            if factor:
                for index in range(column, size + 1):
                    a[row][index] -= factor * a[column][index]
    solution = [0.0] * size
    for row in range(size - 1, -1, -1):
        total = a[row][size] - sum(a[row][index] * solution[index]
                                   for index in range(row + 1, size))
        solution[row] = total / a[row][row]
    return solution


def lsd_friction_torque(axle_torque_nm: float, bias_ratio: float) -> float:
    """Friction torque [N m] a slipping limited-slip differential moves to its slower wheel.

    Each wheel gets ``T/2 -+ f`` of the axle torque ``T`` that reaches the differential, so the
    wheel torques stand in the ratio ``TBR`` when ``f = (|T|/2)(TBR - 1)/(TBR + 1)``. An open
    differential (TBR 1) has none.
    """
    return 0.5 * abs(axle_torque_nm) * (bias_ratio - 1.0) / (bias_ratio + 1.0)


@dataclass(slots=True)
class _Axle:
    """A driven or undriven axle: wheel indices, differential state.

    ``torque_nm`` is the torque the axle's differential received over the last step (the
    driveline's share net of the torque that spun up the engine and driveshaft); ``sense`` is
    +1 when a slipping differential's friction torque acts forward on the left wheel (the
    slower one), -1 when on the right.
    """

    wheels: tuple[int, int]
    drive_share: float
    bias_ratio: float
    stuck: bool
    torque_nm: float = 0.0
    sense: float = 1.0


class LongitudinalSimulator:
    """Simulates one scenario on one vehicle; iterate :meth:`run` for the output samples.

    A closed loop drives it step by step instead: :meth:`sample` at each output instant, then
    :meth:`step` with its own torque request until the next one (``time_s`` and
    ``steps_taken`` count the steps).

    Args:
        params: The vehicle and drivetrain (its road friction is ignored: the scenario's
            friction profile is the truth).
        scenario: Torque, gears, friction and duration.
        settings: Step, sampling and tire settings.
    """

    def __init__(self, params: TractionParams, scenario: Scenario,
                 settings: SimSettings | None = None) -> None:
        """Build the model and start at rest in the scenario's first gear."""
        self.params = params
        self.scenario = scenario
        self.settings = settings or SimSettings()
        self.tire: Tire = scenario.tire if scenario.tire is not None else self.settings.tire
        self.model = VehicleModel.from_params(params)
        self._axles = [
            _Axle((0, 1), self.model.front.drive_share, self.model.front.bias_ratio, True),
            _Axle((2, 3), self.model.rear.drive_share, self.model.rear.bias_ratio, True)]
        for axle in self._axles:
            axle.stuck = axle.drive_share > 0.0 and axle.bias_ratio > 1.0
        self._weights = [0.0] * 4
        for axle in self._axles:
            for wheel in axle.wheels:
                self._weights[wheel] = 0.5 * axle.drive_share
        self._driven = [weight > 0.0 for weight in self._weights]
        self.omega = [0.0] * 4
        self.speed_mps = 0.0
        self.distance_m = 0.0
        self.time_s = 0.0
        self.steps_taken = 0
        self._ground_force_n = 0.0
        self._accel_mps2 = 0.0
        # Torque the driveline put on each wheel over the last step [N m].
        self.wheel_torques_nm: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
        self._noise = random.Random(self.settings.noise.seed) if self.settings.noise else None

    def _wheel_frictions(self) -> list[float]:
        friction = self.scenario.friction
        rear_distance = self.distance_m - self.params.vehicle.wheelbase_m
        front_mu = friction.friction_at(self.distance_m)
        rear_mu = friction.friction_at(rear_distance)
        return [front_mu, front_mu, rear_mu, rear_mu]

    def _driven_friction(self, frictions: list[float]) -> float:
        layout = self.params.drivetrain.layout
        if layout is Layout.FWD:
            return frictions[0]
        if layout is Layout.RWD:
            return frictions[2]
        return min(frictions[0], frictions[2])

    def _load_model(self) -> VehicleModel:
        """The model with the body equation's rolling resistance (faded in near rest)."""
        fade = min(1.0, abs(self.speed_mps) / _ROLLING_FADE_MPS)
        if fade == 1.0 or self.model.rolling_resistance_n == 0.0:
            return self.model
        return dataclasses.replace(self.model,
                                   rolling_resistance_n=self.model.rolling_resistance_n * fade)

    def _loads(self) -> tuple[float, float, float, float]:
        direction = 1 if self.speed_mps >= 0.0 else -1
        return wheel_loads(self._load_model(), self._ground_force_n, direction=direction,
                           speed_mps=abs(self.speed_mps)).as_tuple()

    def step(self, requested_torque_nm: float, gear: int) -> float:
        """Advance one integration step (``settings.step_s``) with the engine asked for torque.

        This is the per-step API a closed loop drives (:mod:`tract_estimator.prototype`);
        :meth:`run` is this method fed from the scenario's torque profile and gear schedule.

        Args:
            requested_torque_nm: Torque asked of the engine over the step [N m] (after any shift
                torque cut); the rev limiter may deliver less.
            gear: Gear engaged over the step.

        Returns:
            The engine torque delivered over the step [N m], as its ECU would report it.
        """
        settings, model = self.settings, self.model
        dt, radius = settings.step_s, model.tire_radius_m
        wheel_inertia = self.params.vehicle.wheel_inertia_kgm2
        gear_model = model.gear(gear)
        ratio = gear_model.overall_ratio
        drivetrain = self.params.drivetrain
        coupled_inertia = 0.0
        if ratio != 0.0:
            coupled_inertia = (drivetrain.engine_inertia_kgm2 * ratio * ratio
                               + drivetrain.driveshaft_inertia_kgm2
                               * drivetrain.final_drive_ratio**2)
        weights = self._weights
        input_speed = sum(w * omega for w, omega in zip(weights, self.omega, strict=True))
        engine_speed = abs(ratio * input_speed)
        limiter = min(1.0, max(0.0, (settings.engine_speed_limit_radps - engine_speed)
                               / settings.limiter_band_radps))
        engine_torque = requested_torque_nm * limiter if ratio != 0.0 else 0.0
        input_torque = wheel_torque_nm(engine_torque, gear_model)

        loads = self._loads()
        frictions = self._wheel_frictions()
        speed = self.speed_mps
        floor = settings.slip_speed_floor_mps
        denominator = max(abs(speed), floor)
        forces, d_omega, d_speed = [0.0] * 4, [0.0] * 4, [0.0] * 4
        tire = self.tire
        for wheel in range(4):
            slip = (self.omega[wheel] * radius - speed) / denominator
            forces[wheel] = tire.force_n(frictions[wheel], loads[wheel], slip)
            # Past the peak the slope is negative: left explicit, so the step stays well posed.
            slope = max(tire.slope_n(frictions[wheel], loads[wheel], slip), 0.0)
            d_omega[wheel] = slope * radius / denominator
            if abs(speed) > floor:
                d_speed[wheel] = -slope * self.omega[wheel] * radius / (speed * abs(speed))
            else:
                d_speed[wheel] = -slope / denominator

        direction = 1 if speed >= 0.0 else -1
        resistive = (model.rolling_resistance_n * min(1.0, abs(speed) / _ROLLING_FADE_MPS)
                     + model.drag_n_per_mps2 * speed * speed)
        road_load = direction * resistive + model.weight_grade_n

        lsd = [0.0] * 4
        for axle in self._axles:
            left, right = axle.wheels
            if axle.stuck or axle.drive_share == 0.0 or math.isinf(axle.bias_ratio):
                continue
            # The last step's axle torque: a 1 ms lag that keeps the system linear.
            friction_torque = axle.sense * lsd_friction_torque(axle.torque_nm, axle.bias_ratio)
            lsd[left], lsd[right] = friction_torque, -friction_torque

        # State y = (omega_0..3, v); mass matrix, force vector and its (stabilising) Jacobian.
        size = 5
        mass = [[0.0] * size for _ in range(size)]
        jacobian = [[0.0] * size for _ in range(size)]
        force = [0.0] * size
        for i in range(4):
            for j in range(4):
                mass[i][j] = coupled_inertia * weights[i] * weights[j]
            mass[i][i] += wheel_inertia
            force[i] = weights[i] * input_torque - radius * forces[i] + lsd[i]
            jacobian[i][i] = -radius * d_omega[i]
            jacobian[i][4] = -radius * d_speed[i]
            jacobian[4][i] = d_omega[i]
        mass[4][4] = model.mass_kg
        force[4] = sum(forces) - road_load
        jacobian[4][4] = sum(d_speed) - 2.0 * model.drag_n_per_mps2 * abs(speed)

        # Reduced coordinates: one column per free wheel, one per axle held together, one for v.
        columns: list[list[int]] = []
        for axle in self._axles:
            if axle.stuck:
                columns.append(list(axle.wheels))
            else:
                columns.extend([[axle.wheels[0]], [axle.wheels[1]]])
        columns.append([4])
        reduced = len(columns)
        system = [[0.0] * reduced for _ in range(reduced)]
        rhs = [0.0] * reduced
        for a, rows in enumerate(columns):
            rhs[a] = sum(force[i] for i in rows)
            for b, cols in enumerate(columns):
                system[a][b] = sum(mass[i][j] / dt - jacobian[i][j] for i in rows for j in cols)
        solution = _solve(system, rhs)
        delta = [0.0] * size
        for value, rows in zip(solution, columns, strict=True):
            for i in rows:
                delta[i] = value

        self._update_differentials(delta, mass, force, jacobian, input_torque,
                                   coupled_inertia)
        # What each wheel's equation says the driveline gave it: I_w domega/dt + r F (implicit).
        self.wheel_torques_nm = tuple(
            wheel_inertia * delta[i] / dt + radius * forces[i]
            - sum(jacobian[i][j] * delta[j] for j in range(size)) for i in range(4))
        for wheel in range(4):
            self.omega[wheel] += delta[wheel]
        self.speed_mps += delta[4]
        self._accel_mps2 = delta[4] / dt
        self.distance_m += self.speed_mps * dt
        self._ground_force_n = sum(f for f, driven in zip(forces, self._driven, strict=True)
                                   if driven)
        # A count times the step, not a running sum: sample times stay exact multiples.
        self.steps_taken += 1
        self.time_s = self.steps_taken * dt
        return engine_torque

    def _update_differentials(self, delta: list[float], mass: list[list[float]],
                              force: list[float], jacobian: list[list[float]],
                              input_torque: float, coupled_inertia: float) -> None:
        """Switch limited-slip axles between held together and slipping; record axle torques.

        A held axle breaks away when the internal torque needed to keep its wheels together
        exceeds the friction torque; the friction torque then acts on the wheel that needed
        it (the one that would otherwise fall behind). A slipping axle re-locks when its
        wheels' speed difference, non-zero before the step, reaches zero or changes sign, or,
        on the step after breakaway, when the friction torque pulls the slower wheel ahead.
        """
        dt = self.settings.step_s
        weights = self._weights
        input_accel = sum(weights[i] * delta[i] for i in range(4)) / dt
        for axle in self._axles:
            if axle.drive_share == 0.0:
                continue
            left, right = axle.wheels
            if axle.bias_ratio != 1.0 and not math.isinf(axle.bias_ratio):
                if axle.stuck:
                    torque = axle.drive_share * (input_torque - coupled_inertia * input_accel)
                    # Internal torque the differential had to put on the left wheel to hold it.
                    needed = (sum(mass[left][j] * delta[j] for j in range(5)) / dt
                              - force[left] - sum(jacobian[left][j] * delta[j]
                                                  for j in range(5)))
                    if abs(needed) > lsd_friction_torque(torque, axle.bias_ratio):
                        axle.stuck = False
                        axle.sense = 1.0 if needed > 0.0 else -1.0
                else:
                    before = self.omega[left] - self.omega[right]
                    after = before + delta[left] - delta[right]
                    if before == 0.0:
                        relock = after * axle.sense > 0.0
                    else:
                        relock = after == 0.0 or (before > 0.0) != (after > 0.0)
                    if relock:
                        mean = 0.5 * (self.omega[left] + delta[left] + self.omega[right]
                                      + delta[right])
                        delta[left] = mean - self.omega[left]
                        delta[right] = mean - self.omega[right]
                        axle.stuck = True
                    elif after != 0.0:
                        axle.sense = 1.0 if after < 0.0 else -1.0
            # Equal wheel weights on an axle: re-locking leaves the input speed's change as is.
            axle.torque_nm = axle.drive_share * (input_torque - coupled_inertia * input_accel)

    def sample(self, engine_torque_nm: float, gear: int) -> SimSample:
        """What the sensors and the truth say now (at :attr:`time_s`).

        Args:
            engine_torque_nm: The engine torque of the last step (what :meth:`step` returned; 0
                before the first step), reported with the torque noise when noise is on.
            gear: The gear of the last step.
        """
        radius = self.model.tire_radius_m
        speed = self.speed_mps
        denominator = max(abs(speed), self.settings.slip_speed_floor_mps)
        fl, fr, rl, rr = ((omega * radius - speed) / denominator for omega in self.omega)
        frictions = self._wheel_frictions()
        mu = self._driven_friction(frictions)
        direction = self.model.gear(gear).direction
        limit = traction_limit(self._load_model(), friction_coefficient=mu,
                               direction=direction, speed_mps=abs(speed))
        w0, w1, w2, w3 = self.omega
        torque = engine_torque_nm
        noise = self.settings.noise
        if self._noise is not None and noise is not None:
            gauss = self._noise.gauss
            w0, w1, w2, w3 = (w + gauss(0.0, noise.wheel_speed_radps) for w in self.omega)
            torque += gauss(0.0, noise.torque_nm)
        return SimSample(
            time_s=self.time_s, engine_torque_nm=torque, gear=gear,
            wheel_speeds_radps=(w0, w1, w2, w3), loads_n=self._loads(),
            drive_force_n=self._ground_force_n, traction_limit_n=limit.force_n,
            speed_mps=speed, accel_mps2=self._accel_mps2, distance_m=self.distance_m,
            friction_coefficient=mu, slip_ratio=(fl, fr, rl, rr))

    def run(self) -> Iterator[SimSample]:
        """Simulate the whole scenario, yielding a sample every output period from t = 0."""
        settings, scenario = self.settings, self.scenario
        steps_per_output = round(settings.output_period_s / settings.step_s)
        total_steps = round(scenario.duration_s / settings.step_s)
        gear = scenario.gears.gear(0.0)
        engine_torque = 0.0
        for step in range(total_steps + 1):
            time_s = step * settings.step_s
            if step % steps_per_output == 0:
                yield self.sample(engine_torque, gear)
            if step == total_steps:
                break
            gear = scenario.gears.gear(time_s)
            requested = (scenario.torque.torque_nm(time_s)
                         * scenario.gears.torque_factor(time_s))
            engine_torque = self.step(requested, gear)
