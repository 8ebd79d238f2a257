"""Physical constants and the unit conversions the book's examples need.

Gillespie works in US customary units; the product works in SI. Conversions live here once so
that configuration files, tests and the CLI agree on them.
"""

from __future__ import annotations

import math
from enum import StrEnum

STANDARD_GRAVITY_MPS2 = 9.80665
"""Standard acceleration of gravity [m/s^2]."""

METRE_PER_INCH = 0.0254
METRE_PER_FOOT = 0.3048
NEWTON_PER_POUND_FORCE = 4.4482216152605
NEWTON_METRE_PER_FOOT_POUND = NEWTON_PER_POUND_FORCE * METRE_PER_FOOT
NEWTON_METRE_PER_INCH_POUND = NEWTON_PER_POUND_FORCE * METRE_PER_INCH
METRE_PER_SECOND_PER_MPH = 0.44704


def lbf_to_n(force_lbf: float) -> float:
    """Convert a force in pound-force to newtons."""
    return force_lbf * NEWTON_PER_POUND_FORCE


def n_to_lbf(force_n: float) -> float:
    """Convert a force in newtons to pound-force."""
    return force_n / NEWTON_PER_POUND_FORCE


def weight_lbf_to_mass_kg(weight_lbf: float) -> float:
    """Mass [kg] of a body whose weight under standard gravity is ``weight_lbf`` [lbf]."""
    return lbf_to_n(weight_lbf) / STANDARD_GRAVITY_MPS2


def ft_lb_per_deg_to_nm_per_rad(stiffness_ft_lb_per_deg: float) -> float:
    """Convert a roll stiffness in ft-lb/deg to N m/rad."""
    return stiffness_ft_lb_per_deg * NEWTON_METRE_PER_FOOT_POUND * 180.0 / math.pi


def mps_to_mph(speed_mps: float) -> float:
    """Convert a speed in m/s to miles per hour."""
    return speed_mps / METRE_PER_SECOND_PER_MPH


class TorqueUnit(StrEnum):
    """Units an engine torque may come in (CAN signal maps, ``inputs.engine_torque.unit``)."""

    NEWTON_METRE = 'N*m'
    PERCENT = '%'
    """Percent of a reference torque, for cars that publish only that."""


class SpeedUnit(StrEnum):
    """Units a wheel speed may come in; the linear ones need the tire radius."""

    RADIANS_PER_SECOND = 'rad/s'
    REVOLUTIONS_PER_MINUTE = 'rpm'
    KILOMETRES_PER_HOUR = 'km/h'
    METRES_PER_SECOND = 'm/s'
    MILES_PER_HOUR = 'mph'


LINEAR_SPEED_UNITS = frozenset({SpeedUnit.KILOMETRES_PER_HOUR, SpeedUnit.METRES_PER_SECOND,
                                SpeedUnit.MILES_PER_HOUR})
"""Wheel-speed units of the wheel's rim speed, converted with the tire radius."""

_METRES_PER_SECOND_PER_UNIT = {
    SpeedUnit.KILOMETRES_PER_HOUR: 1.0 / 3.6,
    SpeedUnit.METRES_PER_SECOND: 1.0,
    SpeedUnit.MILES_PER_HOUR: METRE_PER_SECOND_PER_MPH,
}


def radps_per_speed_unit(unit: SpeedUnit, tire_radius_m: float | None = None) -> float:
    """Wheel speed [rad/s] per one ``unit``; a linear unit divides by ``tire_radius_m`` [m].

    Raises ValueError for a linear unit without a positive tire radius.
    """
    if unit is SpeedUnit.RADIANS_PER_SECOND:
        return 1.0
    if unit is SpeedUnit.REVOLUTIONS_PER_MINUTE:
        return 2.0 * math.pi / 60.0
    if tire_radius_m is None or not tire_radius_m > 0.0:
        raise ValueError(f'wheel speeds in {unit.value} need a tire radius > 0 m, '
                         f'got {tire_radius_m!r}')
    return _METRES_PER_SECOND_PER_UNIT[unit] / tire_radius_m
