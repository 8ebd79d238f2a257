"""tract_estimator: onboard traction estimation for ROS 2 (Gillespie ch. 2)."""

__version__ = '0.1.0'
