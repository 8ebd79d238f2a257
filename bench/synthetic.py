"""A cheap synthetic 100 Hz drive, written as CDR directly: for long bags in little time.

Not the simulator (which steps the physics at 1 kHz): torque, gear and wheel speeds follow
closed-form curves that keep the estimator busy (launches, shifts, some wheel slip), each
input at 100 Hz, stamped from the simulator's epoch with its transport delays, so a one-hour
bag holds 1.08 million messages and takes seconds to write. No truth topics: this is the shape
of a recording from a vehicle.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.messages.cdr import encode_engine_torque, encode_gear_state, encode_wheel_quad
from tract_estimator.messages.topics import INPUT_TOPICS
from tract_estimator.sim.record import SIM_EPOCH_NS

GENERATOR_VERSION = '1'
"""Bump when the bags change, so that cached copies are rebuilt."""

RATE_HZ = 100
FRAME_ID = 'base_link'
TIRE_RADIUS_M = 0.3302
_DELAY_NS = {'engine_torque': 200_000, 'gear': 300_000, 'wheel_speeds': 500_000}
_CYCLE_S = 30.0
"""One launch-and-cruise cycle: the drive repeats every 30 s."""


def _drive(time_s: float) -> tuple[float, int, tuple[float, float, float, float]]:
    phase = time_s % _CYCLE_S
    speed = 2.0 + 28.0 * math.sin(math.pi * phase / _CYCLE_S)
    gear = min(5, 1 + int(speed / 7.0))
    torque = 60.0 + 140.0 * math.cos(math.pi * phase / _CYCLE_S) ** 2
    omega = speed / TIRE_RADIUS_M
    slip = 0.04 * torque / 200.0
    return torque, gear, (omega, omega * 1.001, omega * (1.0 + slip), omega * (1.0 + slip * 0.9))


def write_bag(path: str | os.PathLike[str], *, duration_s: float) -> int:
    """Write ``duration_s`` of synthetic drive to ``path``; return the message count."""
    ticks = round(duration_s * RATE_HZ)
    period_ns = 1_000_000_000 // RATE_HZ
    with BagWriter(path) as writer:
        ids = {name: writer.add_topic(f'/{name}', INPUT_TOPICS[name],
                                      qos=OfferedQos.SENSOR_DATA)
               for name in ('engine_torque', 'gear', 'wheel_speeds')}
        for tick in range(ticks):
            stamp = SIM_EPOCH_NS + tick * period_ns
            torque, gear, speeds = _drive(tick / RATE_HZ)
            writer.write(ids['engine_torque'], stamp + _DELAY_NS['engine_torque'],
                         encode_engine_torque(stamp, FRAME_ID, torque))
            writer.write(ids['gear'], stamp + _DELAY_NS['gear'],
                         encode_gear_state(stamp, FRAME_ID, gear))
            writer.write(ids['wheel_speeds'], stamp + _DELAY_NS['wheel_speeds'],
                         encode_wheel_quad(stamp, FRAME_ID, speeds))
        return writer.message_count


def cached_bag(directory: Path, *, duration_s: float) -> Path:
    """The synthetic bag of ``duration_s`` under ``directory``, written unless already there."""
    path = directory / f'synthetic-v{GENERATOR_VERSION}-{duration_s:g}s.mcap'
    if not path.is_file():
        directory.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix('.partial')
        write_bag(partial, duration_s=duration_s)
        partial.replace(path)
    return path
