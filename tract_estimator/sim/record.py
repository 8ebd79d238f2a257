"""Run a scenario and record it as a rosbag2-compatible MCAP bag, byte-for-byte reproducible.

Stamps count from the fixed :data:`SIM_EPOCH_NS`, never the wall clock. Each sample is stamped
with its simulated time; its log time adds a fixed per-topic transport delay (torque, then gear,
then wheel speeds), so that log-time order is unambiguous and the estimator sees the torque of
a tick before that tick's wheel speeds, as it would live. Truth topics share the wheel speeds'
stamp and log time. :class:`SampleWriter` and :class:`GearReport` are shared with the bags of
``tract prototype`` runs.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.config.params_file import load_params
from tract_estimator.core.cap import traction_margin
from tract_estimator.messages.cdr import encode
from tract_estimator.messages.layouts import LAYOUTS
from tract_estimator.messages.topics import INPUT_TOPICS, TRUTH_TOPICS, topic_name
from tract_estimator.sim.scenarios import Scenario
from tract_estimator.sim.vehicle import LongitudinalSimulator, SimSample, SimSettings

SIM_EPOCH_NS = 1_700_000_000_000_000_000
"""Stamp of t = 0 in every simulated bag: 2023-11-14T22:13:20Z."""

FRAME_ID = 'base_link'
"""Frame id of every message the simulator records."""

DELAY_NS = {'engine_torque': 200_000, 'gear': 300_000, 'wheel_speeds': 500_000}
"""Transport delay from stamp to log time per input [ns]; truth shares the wheel speeds'."""


class GearReport:
    """When a recording sends the gear: on every change, and every ``period_ns`` between.

    Args:
        period_ns: Longest time between two gear messages [ns].
    """

    def __init__(self, period_ns: int) -> None:
        """Nothing sent yet."""
        self.period_ns = period_ns
        self._last_gear: int | None = None
        self._next_ns = 0

    def due(self, offset_ns: int, gear: int) -> bool:
        """Whether the gear is sent at ``offset_ns`` [ns since the start]; records it if so."""
        if gear != self._last_gear or offset_ns >= self._next_ns:
            self._last_gear = gear
            self._next_ns = offset_ns + self.period_ns
            return True
        return False


class SampleWriter:
    """Writes simulator samples into a bag: the three inputs and the truth, as ``tract sim``.

    Args:
        writer: The bag.
        namespace: Namespace of the topics ('' for the root namespace).
    """

    def __init__(self, writer: BagWriter, namespace: str = '') -> None:
        """Add the input and truth channels."""
        self._writer = writer
        self._ids = {name: writer.add_topic(topic_name(namespace, name), type_name,
                                            qos=OfferedQos.SENSOR_DATA)
                     for name, type_name in INPUT_TOPICS.items()}
        self._ids.update({name: writer.add_topic(topic_name(namespace, name), type_name,
                                                 qos=OfferedQos.RELIABLE)
                          for name, type_name in TRUTH_TOPICS.items()})

    def write(self, sample: SimSample, stamp_ns: int, *, gear_sent: bool) -> int:
        """Write ``sample``'s inputs (the gear only if ``gear_sent``) and truth at ``stamp_ns``.

        Returns:
            The log time of the wheel speeds (and the truth) [ns].
        """
        writer, ids = self._writer, self._ids
        writer.write(ids['engine_torque'], stamp_ns + DELAY_NS['engine_torque'],
                     _message('engine_torque', stamp_ns, (sample.engine_torque_nm,)))
        if gear_sent:
            writer.write(ids['gear'], stamp_ns + DELAY_NS['gear'],
                         _message('gear', stamp_ns, (sample.gear,)))
        wheel_log = stamp_ns + DELAY_NS['wheel_speeds']
        writer.write(ids['wheel_speeds'], wheel_log,
                     _message('wheel_speeds', stamp_ns, sample.wheel_speeds_radps))
        writer.write(ids['truth/wheel_loads'], wheel_log,
                     _message('truth/wheel_loads', stamp_ns, sample.loads_n))
        writer.write(ids['truth/traction_state'], wheel_log,
                     _message('truth/traction_state', stamp_ns, truth_state_values(sample)))
        return wheel_log


def truth_state_values(sample: SimSample) -> tuple[float | int, ...]:
    """The ``truth/traction_state`` field values of a sample (see ``TRUTH_TOPICS``).

    The margin is :func:`~tract_estimator.core.cap.traction_margin` of the true ground force
    and the limit at the true friction, as the estimator computes its own.
    """
    return (sample.drive_force_n, sample.traction_limit_n,
            traction_margin(sample.drive_force_n, sample.traction_limit_n), sample.speed_mps,
            sample.accel_mps2, sample.friction_coefficient, *sample.slip_ratio, 0)


_TOPIC_LAYOUTS = {name: LAYOUTS[type_name]
                  for name, type_name in (*INPUT_TOPICS.items(), *TRUTH_TOPICS.items())}


def _message(name: str, stamp_ns: int, values: tuple[float | int, ...]) -> bytes:
    return encode(_TOPIC_LAYOUTS[name], stamp_ns, FRAME_ID, values)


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
    gears = GearReport(round(simulator.settings.gear_period_s * 1e9))
    with BagWriter(out_path) as writer:
        samples = SampleWriter(writer, namespace)
        for index, sample in enumerate(simulator.run()):
            offset_ns = round(sample.time_s * 1e9)
            samples.write(sample, SIM_EPOCH_NS + offset_ns,
                          gear_sent=gears.due(offset_ns, sample.gear))
            if progress is not None and index % 100 == 0:
                progress(sample.time_s / scenario.duration_s)
        count = writer.message_count
    return RecordSummary(path=Path(out_path), messages=count, duration_s=scenario.duration_s)
