"""Tire-force observer: each wheel's ground force from its torque balance (Gillespie eq 2-9).

For wheel ``i`` of inertia ``I_w`` and radius ``r``, ``I_w domega_i/dt = T_i - r F_x,i``: the
ground force is what the torque the driveline gives the wheel does not spend spinning it up,

    F_x,i = (T_i - I_w domega_i/dt) / r.

The driveline delivers ``T_in = T_e N_tf eta_tf`` (``T_e N_tf / eta_tf`` while the engine
brakes) to the driven wheels together, less what spins the engine, transmission and driveshaft
up, ``J domega_in/dt`` with ``J = (I_e + I_t) N_tf^2 + I_d N_f^2`` and ``omega_in`` the driven
wheels' speed weighted by their shares of the drive. Axle ``a`` gets ``s_a`` of it (the centre
split of an AWD car) and shares it between its wheels as its differential does:

* **open**: half each;
* **limited slip, slipping** (the wheels' speeds differ): ``T_a/2 + f`` to the slower and
  ``T_a/2 - f`` to the faster wheel, ``f = (|T_a|/2)(TBR - 1)/(TBR + 1)``;
* **locked, or limited slip held together**: the axle's total force is observed, and it is
  shared in proportion to the wheels' normal loads (both wheels at one slip use the same share
  of their grip).

Undriven wheels see only their own inertia. ``domega/dt`` is the difference quotient of two
consecutive samples, ``(omega_k - omega_{k-1}) / dt``, the exact mean derivative over the
interval. Torque and derivative are combined per sample into a raw force, and the forces go
through one first-order low-pass ``y += alpha (x - y)``, ``alpha = 1 - exp(-dt / tau)``:
the filter is linear, so the torque and the inertia terms see the same lag.

**Lag and noise.** The force lags the truth by about ``tau + dt/2`` (the filter's group delay
plus half a sample). White wheel-speed noise of standard deviation ``sigma`` [rad/s] gives a
derivative noise of ``sigma alpha sqrt(2 / (2 - alpha)) / dt`` [rad/s^2] after the filter:
with ``tau = 20 ms``, 43.9 sigma per second at 100 Hz and 49.4 sigma at 1 kHz; the force noise
is that times ``I_w / r`` (and ``(J + I_w)/r`` through the driveline term). See
``docs/friction.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.driveline import GearModel, wheel_torque_nm
from tract_estimator.core.model import AxleModel, VehicleModel

WheelQuad = tuple[float, float, float, float]

HELD_SPEED_TOLERANCE: Final = 0.01
"""Relative speed difference below which a limited-slip axle's wheels count as held together."""
_HELD_SPEED_FLOOR_RADPS: Final = 0.1
_fsum: Final = math.fsum
"""``math.fsum`` bound once (the compiled module would look it up on ``math`` at each call)."""


@dataclass(slots=True)
class ObserverState:
    """The observer between two samples.

    Attributes:
        stamp_ns: Stamp of the last sample taken [ns].
        wheel_speeds_radps: Its wheel speeds [rad/s].
        raw_forces_n: Ground force of each wheel over the last interval, unfiltered,
            positive forward [N]; meaningful once ``primed``.
        forces_n: The same through the low-pass [N].
        dt_s: Length of the last interval [s].
        primed: Whether the forces hold values (from the second sample on).
    """

    stamp_ns: Final[int]
    wheel_speeds_radps: Final[WheelQuad]
    raw_forces_n: Final[WheelQuad]
    forces_n: Final[WheelQuad]
    dt_s: Final[float]
    primed: Final[bool]

    def __init__(self, stamp_ns: int, wheel_speeds_radps: WheelQuad,
                 raw_forces_n: WheelQuad = (0.0, 0.0, 0.0, 0.0),
                 forces_n: WheelQuad = (0.0, 0.0, 0.0, 0.0), dt_s: float = 0.0,
                 primed: bool = False) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.stamp_ns = stamp_ns
        self.wheel_speeds_radps = wheel_speeds_radps
        self.raw_forces_n = raw_forces_n
        self.forces_n = forces_n
        self.dt_s = dt_s
        self.primed = primed

    def driven_force_n(self, driven: tuple[bool, bool, bool, bool]) -> float:
        """Sum of the filtered ground forces of the ``driven`` wheels [N]."""
        # Wheel by wheel, by name: an index into the compiled tuples would box them each time.
        force_fl, force_fr, force_rl, force_rr = self.forces_n
        driven_fl, driven_fr, driven_rl, driven_rr = driven
        forces: list[float] = []
        if driven_fl:
            forces.append(force_fl)
        if driven_fr:
            forces.append(force_fr)
        if driven_rl:
            forces.append(force_rl)
        if driven_rr:
            forces.append(force_rr)
        if len(forces) == 2:
            # One driven axle: when the IEEE sum of the two is finite (so are both) and not
            # zero, it is what fsum gives (both round the exact sum to nearest even), without
            # the call; fsum decides the rest (an infinity, an overflow, the sign of a zero).
            total = forces[0] + forces[1]
            if total != 0.0 and not (math.isinf(total) or math.isnan(total)):
                return total
        return _fsum(forces)


def _axle_torques(torque_nm: float, differential_bias: float, omega_left: float,
                  omega_right: float) -> tuple[float, float] | None:
    """The torques an open or slipping limited-slip differential gives (left, right) [N m].

    None when the wheels share the torque in an unknown way (locked, or held together).
    """
    half = 0.5 * torque_nm
    if differential_bias == 1.0:
        return half, half
    if math.isinf(differential_bias):
        return None
    tolerance = HELD_SPEED_TOLERANCE * max(abs(omega_left), abs(omega_right),
                                           _HELD_SPEED_FLOOR_RADPS / HELD_SPEED_TOLERANCE)
    if abs(omega_left - omega_right) <= tolerance:
        return None
    friction = 0.5 * abs(torque_nm) * (differential_bias - 1.0) / (differential_bias + 1.0)
    # The friction torque moves drive from the faster wheel to the slower one.
    if abs(omega_left) < abs(omega_right):
        return half + friction, half - friction
    return half - friction, half + friction


def raw_forces_n(model: VehicleModel, gear: GearModel, engine_torque_nm: float,
                 accelerations_radps2: WheelQuad, wheel_speeds_radps: WheelQuad,
                 loads_n: WheelQuad) -> WheelQuad:
    """Ground force of each wheel from one interval's torque and wheel accelerations [N].

    Args:
        model: The vehicle.
        gear: The engaged gear.
        engine_torque_nm: Engine torque over the interval [N m].
        accelerations_radps2: Mean angular acceleration of each wheel over it [rad/s^2].
        wheel_speeds_radps: Wheel speeds at its end [rad/s] (which limited-slip wheel is
            slower).
        loads_n: Normal loads [N] that share a locked or held axle's force between its wheels.
    """
    inertia = model.wheel_inertia_kgm2
    radius = model.tire_radius_m
    weights = model.drive_weights
    input_accel = (weights[0] * accelerations_radps2[0] + weights[1] * accelerations_radps2[1]
                   + weights[2] * accelerations_radps2[2]
                   + weights[3] * accelerations_radps2[3])
    net = wheel_torque_nm(engine_torque_nm, gear) - gear.driveline_inertia_kgm2 * input_accel
    accel_fl, accel_fr, accel_rl, accel_rr = accelerations_radps2
    speed_fl, speed_fr, speed_rl, speed_rr = wheel_speeds_radps
    load_fl, load_fr, load_rl, load_rr = loads_n
    # The front axle, then the rear, by name (indexing the compiled tuples would box them).
    front_left, front_right = _axle_forces(
        model.front, net, radius, -inertia * accel_fl / radius, -inertia * accel_fr / radius,
        speed_fl, speed_fr, load_fl, load_fr)
    rear_left, rear_right = _axle_forces(
        model.rear, net, radius, -inertia * accel_rl / radius, -inertia * accel_rr / radius,
        speed_rl, speed_rr, load_rl, load_rr)
    return (front_left, front_right, rear_left, rear_right)


def _axle_forces(axle: AxleModel, net_torque_nm: float, radius: float, left_n: float,
                 right_n: float, omega_left: float, omega_right: float, load_left_n: float,
                 load_right_n: float) -> tuple[float, float]:
    """One axle's ground forces (left, right) [N] from the wheels' own inertia forces.

    An undriven axle keeps them; a driven one adds its share of ``net_torque_nm`` as its
    differential splits it, or, when that split is unknown, shares the total by load.
    """
    if axle.drive_share <= 0.0:
        return left_n, right_n
    torque = axle.drive_share * net_torque_nm
    shared = _axle_torques(torque, axle.bias_ratio, omega_left, omega_right)
    if shared is not None:
        return left_n + shared[0] / radius, right_n + shared[1] / radius
    total = torque / radius + left_n + right_n
    load_sum = load_left_n + load_right_n
    share = 0.5 if load_sum <= 0.0 else min(max(load_left_n / load_sum, 0.0), 1.0)
    return share * total, (1.0 - share) * total


def observe(model: VehicleModel, state: ObserverState | None, *, stamp_ns: int,
            wheel_speeds_radps: WheelQuad, engine_torque_nm: float, gear: GearModel,
            loads_n: WheelQuad, time_constant_s: float, max_gap_s: float) -> ObserverState:
    """Take one wheel-speed sample into the observer and return its new state.

    The first sample, a sample not after the previous one, and one more than ``max_gap_s``
    after it start the observer afresh (not primed: no derivative yet).

    Args:
        model: The vehicle.
        state: The state after the previous sample; None before the first.
        stamp_ns: The sample's stamp [ns].
        wheel_speeds_radps: Its wheel speeds [rad/s].
        engine_torque_nm: The engine torque in force over the interval that ends here [N m].
        gear: The gear engaged over it.
        loads_n: Normal loads [N] for sharing a locked axle's force (see
            :func:`raw_forces_n`).
        time_constant_s: The low-pass time constant tau [s], > 0.
        max_gap_s: Longest interval the derivative is taken over [s].
    """
    if state is None:
        return ObserverState(stamp_ns=stamp_ns, wheel_speeds_radps=wheel_speeds_radps)
    dt = (stamp_ns - state.stamp_ns) * 1e-9
    if not 0.0 < dt <= max_gap_s:
        return ObserverState(stamp_ns=stamp_ns, wheel_speeds_radps=wheel_speeds_radps)
    previous = state.wheel_speeds_radps
    accelerations = ((wheel_speeds_radps[0] - previous[0]) / dt,
                     (wheel_speeds_radps[1] - previous[1]) / dt,
                     (wheel_speeds_radps[2] - previous[2]) / dt,
                     (wheel_speeds_radps[3] - previous[3]) / dt)
    raw = raw_forces_n(model, gear, engine_torque_nm, accelerations, wheel_speeds_radps,
                       loads_n)
    if not state.primed:
        return ObserverState(stamp_ns=stamp_ns, wheel_speeds_radps=wheel_speeds_radps,
                             raw_forces_n=raw, forces_n=raw, dt_s=dt, primed=True)
    alpha = 1.0 - math.exp(-dt / time_constant_s)
    old = state.forces_n
    filtered = (old[0] + alpha * (raw[0] - old[0]), old[1] + alpha * (raw[1] - old[1]),
                old[2] + alpha * (raw[2] - old[2]), old[3] + alpha * (raw[3] - old[3]))
    return ObserverState(stamp_ns=stamp_ns, wheel_speeds_radps=wheel_speeds_radps,
                         raw_forces_n=raw, forces_n=filtered, dt_s=dt, primed=True)


register_pickling(globals())
