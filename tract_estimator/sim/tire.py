"""Longitudinal tire force: a simplified Pacejka magic formula.

``F_x = mu F_z sin(C atan(B k - E (B k - atan(B k))))`` with slip ratio ``k``. The peak factor is
``D = mu F_z``, so the largest force a tire passes is exactly mu times its load, the quantity the
traction limits of the core are built on. The default coefficients are Pacejka's commonly quoted
dry-tarmac values: the force peaks at ``k ~ 0.18`` and falls slowly beyond it (to ~0.91 of the
peak at ``k = 1``), so a spinning wheel still transmits nearly ``mu F_z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class MagicFormula:
    """Shape of the normalised force curve ``F_x / (mu F_z)`` against slip ratio.

    Attributes:
        stiffness_b: B, stiffness factor; the initial slope is ``B C`` per unit slip.
        shape_c: C, shape factor; sets how far the force falls after the peak.
        curvature_e: E, curvature factor (< 1); moves the peak and flattens the fall.
    """

    stiffness_b: float = 10.0
    shape_c: float = 1.9
    curvature_e: float = 0.97

    def force_ratio(self, slip: float) -> float:
        """``F_x / (mu F_z)`` at slip ratio ``slip`` (odd in slip, peak 1)."""
        x = self.stiffness_b * slip
        phi = x - self.curvature_e * (x - math.atan(x))
        return math.sin(self.shape_c * math.atan(phi))

    def slope(self, slip: float) -> float:
        """d(force ratio)/d(slip) at ``slip``: ``B C`` at zero slip, negative past the peak."""
        x = self.stiffness_b * slip
        phi = x - self.curvature_e * (x - math.atan(x))
        dphi = self.stiffness_b * (1.0 - self.curvature_e + self.curvature_e / (1.0 + x * x))
        angle = self.shape_c * math.atan(phi)
        return math.cos(angle) * self.shape_c / (1.0 + phi * phi) * dphi

    def force_n(self, friction_coefficient: float, load_n: float, slip: float) -> float:
        """Longitudinal force [N] of a tire with peak ``mu F_z`` at slip ratio ``slip``."""
        peak = friction_coefficient * max(load_n, 0.0)
        return peak * self.force_ratio(slip)

    def slope_n(self, friction_coefficient: float, load_n: float, slip: float) -> float:
        """d(force)/d(slip) [N per unit slip] at ``slip``."""
        peak = friction_coefficient * max(load_n, 0.0)
        return peak * self.slope(slip)


@dataclass(frozen=True, slots=True)
class LoadSensitiveTire:
    """Burckhardt's force-slip curve with a peak friction that falls as the load rises.

    ``F_x = mu F_z (1 - k (F_z / F_z0 - 1)) g(|k|) sign(k)`` with Burckhardt's shape
    ``g(s) = (c1 (1 - exp(-c2 s)) - c3 s) / g_max``, normalised to a peak of 1. Unlike the magic
    formula of :class:`MagicFormula` (whose peak is exactly ``mu F_z`` and whose force stays at
    ~0.91 of it when spinning), this tire's peak depends on its load (a lightly loaded wheel
    grips a little better per newton), its slip stiffness does not scale with mu, and its
    spinning force falls to about 0.65 of the peak: nothing the estimator assumes. The default
    coefficients are Burckhardt's dry asphalt ones, the load sensitivity a typical car tire's.

    Attributes:
        c1: Burckhardt's c1.
        c2: Burckhardt's c2.
        c3: Burckhardt's c3.
        load_sensitivity: ``k``: the relative fall of the peak per relative rise of the load.
        nominal_load_n: ``F_z0``, the load at which the peak is ``mu F_z`` [N].
    """

    c1: float = 1.2801
    c2: float = 23.99
    c3: float = 0.52
    load_sensitivity: float = 0.1
    nominal_load_n: float = 4000.0

    @property
    def _peak_shape(self) -> float:
        """Largest value of the unnormalised shape, at ``s = ln(c1 c2 / c3) / c2``."""
        slip = math.log(self.c1 * self.c2 / self.c3) / self.c2
        return self.c1 * (1.0 - math.exp(-self.c2 * slip)) - self.c3 * slip

    def _load_factor(self, load_n: float) -> float:
        return 1.0 - self.load_sensitivity * (load_n / self.nominal_load_n - 1.0)

    def force_n(self, friction_coefficient: float, load_n: float, slip: float) -> float:
        """Longitudinal force [N] at slip ratio ``slip`` (odd in slip)."""
        load = max(load_n, 0.0)
        size = abs(slip)
        shape = (self.c1 * (1.0 - math.exp(-self.c2 * size)) - self.c3 * size) / self._peak_shape
        return math.copysign(friction_coefficient * load * self._load_factor(load) * shape,
                             slip)

    def slope_n(self, friction_coefficient: float, load_n: float, slip: float) -> float:
        """d(force)/d(slip) [N per unit slip] (even in slip)."""
        load = max(load_n, 0.0)
        size = abs(slip)
        shape_slope = (self.c1 * self.c2 * math.exp(-self.c2 * size) - self.c3) / self._peak_shape
        return friction_coefficient * load * self._load_factor(load) * shape_slope


Tire = MagicFormula | LoadSensitiveTire
"""A tire model of the simulator: ``force_n`` and ``slope_n`` of mu, load and slip."""
