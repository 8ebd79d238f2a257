"""Which values of an estimate are not finite: such an output is never OK (see the estimator)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from tract_estimator.core.driveline import NEUTRAL

if TYPE_CHECKING:
    from collections.abc import Sequence

    from tract_estimator.core.estimate import Estimate


def is_finite(value: float) -> bool:
    """``math.isfinite(value)``, from the two checks mypyc compiles to C calls.

    (mypyc calls ``math.isfinite`` itself through the interpreter, ``isinf`` and ``isnan`` not.)
    """
    return not (math.isinf(value) or math.isnan(value))


def _all_finite(values: Sequence[float]) -> bool:
    return all(is_finite(value) for value in values)  # mypyc compiles all() of a generator


def all_published_finite(estimate: Estimate, gear: int,
                         loads: tuple[float, float, float, float],
                         friction: tuple[float, float, float, float]) -> bool:
    """Whether :func:`non_finite_values` of these is '' (the common case, in compiled code).

    The values one by one, by name: the compiled tuples are not boxed for it.
    """
    cap = estimate.torque_cap_nm
    if not (is_finite(cap) or (gear == NEUTRAL and cap == math.inf)):
        return False
    load_fl, load_fr, load_rl, load_rr = loads
    slip_fl, slip_fr, slip_rl, slip_rr = estimate.slip_ratio
    mu, std, lower_bound, utilization = friction
    return (is_finite(load_fl) and is_finite(load_fr) and is_finite(load_rl)
            and is_finite(load_rr) and is_finite(estimate.drive_force_n)
            and is_finite(estimate.limit.force_n) and is_finite(estimate.margin)
            and is_finite(estimate.speed_mps) and is_finite(estimate.accel_mps2)
            and is_finite(slip_fl) and is_finite(slip_fr) and is_finite(slip_rl)
            and is_finite(slip_rr) and is_finite(mu) and is_finite(std)
            and is_finite(lower_bound) and is_finite(utilization))


def non_finite_values(estimate: Estimate, gear: int, *,
                      loads: Sequence[float] | None = None,
                      friction: Sequence[float] = ()) -> str:
    """The names of the published values that are not finite, '' when all are.

    Loads (``loads`` when given: those published, else the estimate's), drive force, traction
    limit, margin, speed, acceleration, slip ratios, the friction values (``friction``) and the
    torque cap; the cap is ``+inf`` in neutral by design (no torque reaches the wheels), so that
    one is fine.
    """
    published_loads = estimate.loads.as_tuple() if loads is None else tuple(loads)
    cap = estimate.torque_cap_nm
    cap_ok = is_finite(cap) or (gear == NEUTRAL and cap == math.inf)
    # The common case first: every value finite, checked one by one in compiled code.
    if (cap_ok and _all_finite(published_loads) and is_finite(estimate.drive_force_n)
            and is_finite(estimate.limit.force_n) and is_finite(estimate.margin)
            and is_finite(estimate.speed_mps) and is_finite(estimate.accel_mps2)
            and _all_finite(estimate.slip_ratio) and _all_finite(friction)):
        return ''
    values = {'loads': published_loads, 'drive_force_n': (estimate.drive_force_n,),
              'traction_limit_n': (estimate.limit.force_n,), 'margin': (estimate.margin,),
              'speed_mps': (estimate.speed_mps,), 'accel_mps2': (estimate.accel_mps2,),
              'slip_ratio': estimate.slip_ratio, 'friction': tuple(friction)}
    names = [name for name, items in values.items()
             if not all(math.isfinite(item) for item in items)]
    if not cap_ok:
        names.append('torque_cap_nm')
    return ', '.join(names)
