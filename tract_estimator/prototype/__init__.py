"""Closed-loop traction-control prototyping: simulated car, estimator and controller in a loop.

The estimator runs in process (the runtime Estimator the node uses) or, with ``live``, as the
real node in another process through DDS. No rclpy import happens unless a live run starts.
See ``docs/prototype.md``.
"""

from __future__ import annotations

from tract_estimator.prototype.controllers import (
    BUILTIN_CONTROLLERS,
    CapLimiter,
    CapSlipController,
    ControlInput,
    ControllerFactory,
    ControllerSettings,
    EstimatorState,
    PassThrough,
    TorqueController,
    load_controller,
)
from tract_estimator.prototype.errors import (
    ControllerLoadError,
    ControllerSettingsError,
    LiveLoopError,
    PrototypeError,
)
from tract_estimator.prototype.loop import (
    ClosedLoopRun,
    EstimatorLink,
    InProcessLink,
    LoopSample,
    run_closed_loop,
)
from tract_estimator.prototype.metrics import (
    IdealLaunch,
    LaunchMetrics,
    format_table,
    ideal_launch,
    launch_metrics,
)
from tract_estimator.prototype.record import CONTROLLER_TOPICS, write_run_bag
from tract_estimator.prototype.scenarios import (
    PROTOTYPE_SCENARIOS,
    PrototypeScenario,
    prototype_scenario,
)
from tract_estimator.prototype.session import (
    LiveAgreement,
    PrototypeConfiguration,
    PrototypeRun,
    load_configuration,
    prototype_run,
)

__all__ = [
    'BUILTIN_CONTROLLERS',
    'CONTROLLER_TOPICS',
    'PROTOTYPE_SCENARIOS',
    'CapLimiter',
    'CapSlipController',
    'ClosedLoopRun',
    'ControlInput',
    'ControllerFactory',
    'ControllerLoadError',
    'ControllerSettings',
    'ControllerSettingsError',
    'EstimatorLink',
    'EstimatorState',
    'IdealLaunch',
    'InProcessLink',
    'LaunchMetrics',
    'LiveAgreement',
    'LiveLoopError',
    'LoopSample',
    'PassThrough',
    'PrototypeConfiguration',
    'PrototypeError',
    'PrototypeRun',
    'PrototypeScenario',
    'TorqueController',
    'format_table',
    'ideal_launch',
    'launch_metrics',
    'load_configuration',
    'load_controller',
    'prototype_run',
    'prototype_scenario',
    'run_closed_loop',
    'write_run_bag',
]
