"""The ROS 2 layer: the estimator node, its message conversions, parameters and diagnostics.

Everything here imports rclpy; the core and the runtime below it do not. The package re-exports
nothing, so that ``python -m tract_estimator.ros.node`` does not import the node module twice:
import from the submodules (``tract_estimator.ros.node.TractEstimatorNode``).
"""

from __future__ import annotations

__all__: list[str] = []
