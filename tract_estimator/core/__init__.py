"""The physics core: Gillespie ch. 2 as pure functions over frozen dataclasses, in SI units.

No ROS, no clocks, no logging: everything here can be imported and tested without rclpy.
"""

from __future__ import annotations

from tract_estimator.core.cap import torque_cap_nm, traction_margin
from tract_estimator.core.drive import accel_mps2, drive_force_n
from tract_estimator.core.driveline import (
    NEUTRAL,
    REVERSE,
    GearModel,
    engine_torque_for_force_nm,
    ideal_tractive_force_n,
    rotating_mass_kg,
    wheel_speed_radps,
    wheel_torque_nm,
)
from tract_estimator.core.errors import OperatingPointError, ParameterError
from tract_estimator.core.estimate import Estimate, evaluate
from tract_estimator.core.limits import LimitReason, TractionLimit, traction_limit
from tract_estimator.core.loads import WHEEL_NAMES, WheelLoads, front_axle_load_n, wheel_loads
from tract_estimator.core.model import AxleModel, VehicleModel
from tract_estimator.core.params import (
    AxleType,
    Differential,
    DrivetrainParams,
    Layout,
    RoadParams,
    TractionParams,
    VehicleParams,
)
from tract_estimator.core.slip import slip_ratios, vehicle_speed_mps
from tract_estimator.core.steady_state import SteadyStateLimits, steady_state_limits

__all__ = [
    'NEUTRAL',
    'REVERSE',
    'WHEEL_NAMES',
    'AxleModel',
    'AxleType',
    'Differential',
    'DrivetrainParams',
    'Estimate',
    'GearModel',
    'Layout',
    'LimitReason',
    'OperatingPointError',
    'ParameterError',
    'RoadParams',
    'SteadyStateLimits',
    'TractionLimit',
    'TractionParams',
    'VehicleModel',
    'VehicleParams',
    'WheelLoads',
    'accel_mps2',
    'drive_force_n',
    'engine_torque_for_force_nm',
    'evaluate',
    'front_axle_load_n',
    'ideal_tractive_force_n',
    'rotating_mass_kg',
    'slip_ratios',
    'steady_state_limits',
    'torque_cap_nm',
    'traction_limit',
    'traction_margin',
    'vehicle_speed_mps',
    'wheel_loads',
    'wheel_speed_radps',
    'wheel_torque_nm',
]
