"""Traction-limit estimation for road vehicles.

From engine torque, engaged gear and wheel speeds, tract_estimator estimates the tire normal
loads, the largest tractive force the driven wheels can put on the road, and the
transmission-input torque that keeps them within it. The physics core is typed Python, which
``make setup`` also compiles with mypyc for speed (:mod:`tract_estimator.compiled`); the ROS 2
node and the ``tract`` command-line tool are thin layers over it.
"""

from __future__ import annotations

from tract_estimator import compiled as _compiled

__all__ = ['__version__']

__version__ = '0.1.0'

# Before any compiled module is imported: use their source when the build is stale or when
# TRACT_ESTIMATOR_PURE_PYTHON asks for it.
_compiled.install()
