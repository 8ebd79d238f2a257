"""A user's traction controller: the estimator's cap, lowered and restored by slip, at set rates.

Run it against the built-in ones from the repository root::

    tract prototype --scenario rwd_ice_optimistic --controller cap+slip \
        --controller examples.slip_limiter:SlipLimiter

``tract prototype`` builds it with the ``controller.*`` parameters of the parameter file
(:class:`~tract_estimator.prototype.ControllerSettings`); keys it does not know itself arrive
in ``settings.options``, so this class reads its own two from the same file::

    controller:
      target_slip: 0.1
      reduce_rate_nm_per_s: 400.0    # how fast the limit falls while a wheel slips too much
      recover_rate_nm_per_s: 100.0   # how fast it climbs back while the wheels grip

Any class (or function) taking the settings and returning an object with
``torque_command_nm(inputs) -> float`` works the same way
(:class:`~tract_estimator.prototype.TorqueController`).
"""

from __future__ import annotations

import math

from tract_estimator.prototype import ControlInput, ControllerSettings

DEFAULT_REDUCE_RATE_NM_PER_S = 400.0
DEFAULT_RECOVER_RATE_NM_PER_S = 100.0


def _rate(settings: ControllerSettings, name: str, default: float) -> float:
    value = settings.options.get(name, default)
    if not isinstance(value, float) or not math.isfinite(value) or value <= 0.0:
        raise ValueError(f'controller.{name} = {value!r}: must be a floating-point number > 0')
    return value


class SlipLimiter:
    """A torque limit that starts at the estimator's cap and moves with the driven-wheel slip.

    Every call the limit falls at ``reduce_rate_nm_per_s`` while the largest driven-wheel slip
    exceeds ``target_slip``, and rises at ``recover_rate_nm_per_s`` otherwise, never above the
    published cap nor below zero; the command is the driver's request limited to it. Simpler
    than the built-in PI (``cap+slip``), and it hunts around the target instead of settling.
    """

    def __init__(self, settings: ControllerSettings) -> None:
        """Read the target slip and the two rates."""
        self.target_slip = settings.target_slip
        self.reduce_rate_nm_per_s = _rate(settings, 'reduce_rate_nm_per_s',
                                          DEFAULT_REDUCE_RATE_NM_PER_S)
        self.recover_rate_nm_per_s = _rate(settings, 'recover_rate_nm_per_s',
                                           DEFAULT_RECOVER_RATE_NM_PER_S)
        self.limit_nm: float | None = None

    def torque_command_nm(self, inputs: ControlInput) -> float:
        """The driver's torque limited to the slip-adapted cap [N m]."""
        cap = inputs.state.torque_cap_nm
        limit = cap if self.limit_nm is None else self.limit_nm
        if inputs.driven_slip_ratio > self.target_slip:
            limit -= self.reduce_rate_nm_per_s * inputs.period_s
        else:
            limit += self.recover_rate_nm_per_s * inputs.period_s
        self.limit_nm = min(max(limit, 0.0), cap)
        return min(inputs.driver_torque_nm, self.limit_nm)
