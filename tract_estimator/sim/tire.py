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
