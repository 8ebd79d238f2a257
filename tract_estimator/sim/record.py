"""Run a scenario and record it as a rosbag2-compatible MCAP bag, byte-for-byte reproducible.

Stamps count from the fixed :data:`SIM_EPOCH_NS`, never the wall clock. Each sample is stamped
with its simulated time; its log time adds a fixed per-topic transport delay (torque, then gear,
then wheel speeds), so that log-time order is unambiguous and the estimator sees the torque of
a tick before that tick's wheel speeds, as it would live. Truth topics share the wheel speeds'
stamp and log time.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.config.params_file import load_params
from tract_estimator.messages.cdr import (
    encode_engine_torque,
    encode_gear_state,
    encode_traction_state,
    encode_wheel_quad,
)
from tract_estimator.messages.topics import INPUT_TOPICS, TRUTH_TOPICS, topic_name
from tract_estimator.sim.scenarios import Scenario
from tract_estimator.sim.vehicle import LongitudinalSimulator, SimSettings

SIM_EPOCH_NS = 1_700_000_000_000_000_000
"""Stamp of t = 0 in every simulated bag: 2023-11-14T22:13:20Z."""

FRAME_ID = 'base_link'

_DELAY_NS = {'engine_torque': 200_000, 'gear': 300_000, 'wheel_speeds': 500_000}
"""Transport delay from stamp to log time per input [ns]."""


@dataclass(frozen=True, slots=True)
class RecordSummary:
    """What :func:`record_scenario` wrote.

    Attributes:
        path: The bag.
        messages: Messages written.
        duration_s: Simulated time [s].
    """

    path: Path
    messages: int
    duration_s: float


def record_scenario(scenario: Scenario, out_path: str | os.PathLike[str], *,
                    root: str | os.PathLike[str] = '.', namespace: str = '',
                    settings: SimSettings | None = None,
                    progress: Callable[[float], None] | None = None) -> RecordSummary:
    """Simulate ``scenario`` and write its inputs and truth topics to ``out_path``.

    Args:
        scenario: What to simulate.
        out_path: The MCAP file to write.
        root: Directory that the scenario's parameter path is relative to.
        namespace: Namespace of the recorded topics ('' for the root namespace).
        settings: Simulator settings; the defaults when None.
        progress: Called with the completed fraction 0..1 now and then.

    Raises:
        ParameterFileError: The scenario's parameter file is invalid.
        BagError: The bag cannot be written.
    """
    params = load_params(Path(root) / scenario.params)
    simulator = LongitudinalSimulator(params, scenario, settings)
    gear_period_ns = round(simulator.settings.gear_period_s * 1e9)
    with BagWriter(out_path) as writer:
        channels = {name: writer.add_topic(topic_name(namespace, name), type_name,
                                           qos=OfferedQos.SENSOR_DATA)
                    for name, type_name in INPUT_TOPICS.items()}
        truth = {name: writer.add_topic(topic_name(namespace, name), type_name,
                                        qos=OfferedQos.RELIABLE)
                 for name, type_name in TRUTH_TOPICS.items()}
        last_gear: int | None = None
        next_gear_ns = 0
        for index, sample in enumerate(simulator.run()):
            offset_ns = round(sample.time_s * 1e9)
            stamp = SIM_EPOCH_NS + offset_ns
            writer.write(channels['engine_torque'], stamp + _DELAY_NS['engine_torque'],
                         encode_engine_torque(stamp, FRAME_ID, sample.engine_torque_nm))
            if sample.gear != last_gear or offset_ns >= next_gear_ns:
                writer.write(channels['gear'], stamp + _DELAY_NS['gear'],
                             encode_gear_state(stamp, FRAME_ID, sample.gear))
                last_gear = sample.gear
                next_gear_ns = offset_ns + gear_period_ns
            wheel_log = stamp + _DELAY_NS['wheel_speeds']
            writer.write(channels['wheel_speeds'], wheel_log,
                         encode_wheel_quad(stamp, FRAME_ID, sample.wheel_speeds_radps))
            writer.write(truth['truth/wheel_loads'], wheel_log,
                         encode_wheel_quad(stamp, FRAME_ID, sample.loads_n))
            limit = sample.traction_limit_n
            margin = 1.0 - sample.drive_force_n / limit if limit else 1.0
            writer.write(truth['truth/traction_state'], wheel_log, encode_traction_state(
                stamp, FRAME_ID, drive_force_n=sample.drive_force_n, traction_limit_n=limit,
                margin=margin, speed_mps=sample.speed_mps, accel_mps2=sample.accel_mps2,
                friction_coefficient=sample.friction_coefficient,
                slip_ratio=sample.slip_ratio, status=0))
            if progress is not None and index % 100 == 0:
                progress(sample.time_s / scenario.duration_s)
        count = writer.message_count
    return RecordSummary(path=Path(out_path), messages=count, duration_s=scenario.duration_s)
