"""The body's pitch: load transfer that follows the ground force through a suspension mode.

Gillespie's load transfer (eq 1-7) is quasi-static: the axle loads follow the acceleration at
once. On a car the body first pitches on its springs, and the axles feel the pitch through
the springs and the dampers: with the pitch mode ``I theta'' + C theta' + K theta = M a_x h``,
the transfer is ``(K theta + C theta') / L``. Written for the force, with
``vehicle.pitch_frequency_hz`` ``f`` and ``vehicle.pitch_damping_ratio`` ``zeta``,

    x'' + 2 zeta omega x' + omega^2 x = omega^2 F,      omega = 2 pi f,
    F_b = x + (2 zeta / omega) x',

``F`` the ground force the quasi-static model would transfer at once, ``F_b`` the one whose
transfer the loads show: it rises faster than the mode alone (the dampers pass part of a step
at once) and overshoots after a torque step. Every load is affine in the force, so this is the
same response on each wheel load. The step is the exact solution with ``F`` held over the
interval (zero-order hold), for any sample period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from tract_estimator.compiled import register_pickling


@dataclass(slots=True)
class PitchState:
    """The mode between two samples.

    Attributes:
        mode_n: The mode's state ``x`` [N]: the spring part of the transfer.
        rate_n_per_s: Its rate of change ``x'`` [N/s]: the dampers' part.
        force_n: ``F_b = x + (2 zeta / omega) x'``, the force whose transfer the loads show
            [N].
    """

    mode_n: Final[float]
    rate_n_per_s: Final[float]
    force_n: Final[float]

    def __init__(self, mode_n: float, rate_n_per_s: float = 0.0, force_n: float = 0.0) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.mode_n = mode_n
        self.rate_n_per_s = rate_n_per_s
        self.force_n = force_n

    @classmethod
    def at_rest(cls, force_n: float) -> PitchState:
        """The settled mode under a steady force (also the quasi-static answer)."""
        return cls(mode_n=force_n, force_n=force_n)


def pitch_step(state: PitchState, target_force_n: float, dt_s: float, *, frequency_hz: float,
               damping_ratio: float) -> PitchState:
    """The mode ``dt_s`` later with the ground force held at ``target_force_n``.

    ``frequency_hz`` 0 follows the force at once (quasi-static); a non-positive ``dt_s``
    leaves the state as it is.
    """
    if frequency_hz <= 0.0:
        return PitchState.at_rest(target_force_n)
    if dt_s <= 0.0:
        return state
    omega = 2.0 * math.pi * frequency_hz
    zeta = damping_ratio
    damped = omega * math.sqrt(1.0 - zeta * zeta)
    offset = state.mode_n - target_force_n
    rate = state.rate_n_per_s
    decay = math.exp(-zeta * omega * dt_s)
    cos, sin = math.cos(damped * dt_s), math.sin(damped * dt_s)
    mode = target_force_n + decay * (offset * cos + (rate + zeta * omega * offset) / damped * sin)
    rate = decay * (rate * cos - (omega * omega * offset + zeta * omega * rate) / damped * sin)
    return PitchState(mode_n=mode, rate_n_per_s=rate,
                      force_n=mode + 2.0 * zeta / omega * rate)


register_pickling(globals())
