"""Traction-limit estimation for road vehicles.

From engine torque, engaged gear and wheel speeds, tract_estimator estimates the tire normal
loads, the largest tractive force the driven wheels can put on the road, and the
transmission-input torque that keeps them within it. The physics core is pure Python; the ROS 2
node and the ``tract`` command-line tool are thin layers over it.
"""

from __future__ import annotations

__all__ = ['__version__']

__version__ = '0.1.0'
