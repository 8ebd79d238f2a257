"""Physical constants and the unit conversions the book's examples need.

Gillespie works in US customary units; the product works in SI. Conversions live here once so
that configuration files, tests and the CLI agree on them.
"""

from __future__ import annotations

import math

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
