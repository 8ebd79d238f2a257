"""Vehicle speed and longitudinal wheel slip from the four wheel speeds.

A wheel that already spins is seen here, not only predicted by the load model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from tract_estimator.core.params import Layout

if TYPE_CHECKING:
    from collections.abc import Sequence

DEFAULT_SLIP_SPEED_FLOOR_MPS: Final = 0.5
"""Below this speed the slip denominator is held constant, so slip stays finite at launch."""
_RWD: Final = Layout.RWD
_FWD: Final = Layout.FWD
"""Layouts as constants of the compiled module (core.params is plain Python)."""


def vehicle_speed_mps(layout: Layout, wheel_speeds_radps: tuple[float, float, float, float],
                      tire_radius_m: float, *, engine_braking: bool = False) -> float:
    """Vehicle speed estimate [m/s], signed, from wheel speeds in front_left.. order.

    Rear drive: mean of the free-rolling front wheels; front drive: mean of the rear wheels.
    With all four driven, the wheel that slips least: the one of least speed magnitude under
    drive, of greatest magnitude while the engine brakes (``engine_braking``).
    """
    front_left, front_right, rear_left, rear_right = wheel_speeds_radps
    if layout is _RWD:
        return 0.5 * (front_left + front_right) * tire_radius_m
    if layout is _FWD:
        return 0.5 * (rear_left + rear_right) * tire_radius_m
    pick = max if engine_braking else min
    return pick(wheel_speeds_radps, key=abs) * tire_radius_m


def slip_ratios(wheel_speeds_radps: tuple[float, float, float, float], tire_radius_m: float,
                speed_mps: float, *, speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS,
                ) -> tuple[float, float, float, float]:
    """Slip ratio of each wheel, in front_left, front_right, rear_left, rear_right order."""
    denominator = max(abs(speed_mps), speed_floor_mps)
    fl, fr, rl, rr = wheel_speeds_radps
    return ((fl * tire_radius_m - speed_mps) / denominator,
            (fr * tire_radius_m - speed_mps) / denominator,
            (rl * tire_radius_m - speed_mps) / denominator,
            (rr * tire_radius_m - speed_mps) / denominator)


def drive_slip(slip_ratio: Sequence[float], driven_wheels: Sequence[bool],
               direction: int) -> float:
    """The largest slip of a driven wheel in the drive direction: how far the worst one spins.

    ``direction`` is the engaged gear's (+1 forward, -1 reverse; 0 counts as forward): a wheel
    spinning backwards in reverse has negative slip ratio but positive drive slip.
    """
    sense = -1.0 if direction < 0 else 1.0
    if len(slip_ratio) != len(driven_wheels):
        raise ValueError(f'{len(slip_ratio)} slip ratios for {len(driven_wheels)} wheels')
    # An index loop (mypyc runs zip and generators through the interpreter): the first
    # largest, as max() takes it.
    largest: float | None = None
    for index in range(len(slip_ratio)):
        if driven_wheels[index]:
            slip = sense * slip_ratio[index]
            if largest is None or slip > largest:
                largest = slip
    if largest is None:
        raise ValueError('drive_slip: no driven wheel')
    return largest
