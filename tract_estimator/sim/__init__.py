"""Longitudinal vehicle simulator that makes scenario bags with ground truth."""

from __future__ import annotations

from tract_estimator.sim.record import SIM_EPOCH_NS, RecordSummary, record_scenario
from tract_estimator.sim.scenarios import (
    SCENARIOS,
    FrictionProfile,
    GearSchedule,
    Scenario,
    TorqueProfile,
    scenario,
)
from tract_estimator.sim.tire import LoadSensitiveTire, MagicFormula, Tire
from tract_estimator.sim.vehicle import LongitudinalSimulator, SensorNoise, SimSample, SimSettings

__all__ = [
    'SCENARIOS',
    'SIM_EPOCH_NS',
    'FrictionProfile',
    'GearSchedule',
    'LoadSensitiveTire',
    'LongitudinalSimulator',
    'MagicFormula',
    'RecordSummary',
    'Scenario',
    'SensorNoise',
    'SimSample',
    'SimSettings',
    'Tire',
    'TorqueProfile',
    'record_scenario',
    'scenario',
]
