"""The per-message estimator that the node, offline replay and the prototyping loop share.

It holds the latest accepted inputs, rejects implausible ones, decides the status, and calls
the physics core once per wheel-speed sample. No ROS imports: time comes in with each sample.
"""

from __future__ import annotations

from tract_estimator.runtime.estimator import (
    Estimator,
    EstimatorOutput,
    EstimatorSettings,
    GearSample,
    InputName,
    InputRejection,
    InputStats,
    TorqueSample,
    WheelSpeedSample,
)
from tract_estimator.runtime.outputs import OutputRecord, Status, WheelQuad

__all__ = [
    'Estimator',
    'EstimatorOutput',
    'EstimatorSettings',
    'GearSample',
    'InputName',
    'InputRejection',
    'InputStats',
    'OutputRecord',
    'Status',
    'TorqueSample',
    'WheelQuad',
    'WheelSpeedSample',
]
