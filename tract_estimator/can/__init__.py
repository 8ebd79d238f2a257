"""CAN data in: DBC signal maps, frame decoding and CAN log import, without ROS.

:mod:`mapping` reads the YAML signal map and checks it against a DBC (:mod:`database`),
:mod:`decoder` turns frames into the estimator's torque, gear and wheel-speed samples,
:mod:`log_reader` reads candump, ASC, BLF and TRC logs with python-can, and :mod:`import_log`
writes what a log holds into a bag (``tract import-can``). The live bridge
(:mod:`tract_estimator.ros.can_bridge`) uses the same map and decoder on a python-can bus.
"""

from __future__ import annotations

from tract_estimator.can.database import load_database
from tract_estimator.can.decoder import DecodeCounts, InputDecoder, InputSample
from tract_estimator.can.errors import CanInputError, CanLogError, CanMapError
from tract_estimator.can.import_log import ImportInterrupted, ImportSummary, import_can_log
from tract_estimator.can.log_reader import LOG_FORMATS, CanLogReader, LogProblem
from tract_estimator.can.mapping import (
    WHEELS,
    FrameKey,
    GearSource,
    SignalMap,
    SignalSource,
    TireRadius,
    load_signal_map,
)
from tract_estimator.core.units import SpeedUnit, TorqueUnit

__all__ = [
    'LOG_FORMATS',
    'WHEELS',
    'CanInputError',
    'CanLogError',
    'CanLogReader',
    'CanMapError',
    'DecodeCounts',
    'FrameKey',
    'GearSource',
    'ImportInterrupted',
    'ImportSummary',
    'InputDecoder',
    'InputSample',
    'LogProblem',
    'SignalMap',
    'SignalSource',
    'SpeedUnit',
    'TireRadius',
    'TorqueUnit',
    'import_can_log',
    'load_database',
    'load_signal_map',
]
