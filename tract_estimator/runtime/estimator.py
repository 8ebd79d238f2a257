"""Input bookkeeping, validation and status around :func:`tract_estimator.core.estimate.evaluate`.

Timing: every sample carries ``stamp_ns``, the header stamp of its message (the caller
substitutes the receipt time when a publisher leaves the stamp at zero). An input is stale when
its last accepted sample is older than its timeout *at the stamp of the wheel-speed sample being
processed*. Judging age by stamps rather than by arrival makes offline replay and the live node
agree exactly, whatever the transport delay.

Status of each output, in order of precedence:

* ``STALE``: an input has not arrived yet, or its last accepted value is older than its timeout.
  The estimate is still computed from the last accepted values (torque 0 and neutral before the
  first ones), but the published cap is ``fallback_torque_cap_nm``.
* ``INVALID``: the latest sample of some input was rejected (non-finite, out of range, a gear the
  drivetrain does not have). The last accepted value stays in use until its timeout.
* ``OK``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from tract_estimator.core.driveline import unknown_gear_message
from tract_estimator.core.estimate import Estimate, evaluate
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.params import TractionParams, check_positive
from tract_estimator.core.slip import DEFAULT_SLIP_SPEED_FLOOR_MPS
from tract_estimator.runtime.outputs import OutputRecord, Status, WheelQuad


class InputName(StrEnum):
    """The three inputs, named as their topics."""

    ENGINE_TORQUE = 'engine_torque'
    GEAR = 'gear'
    WHEEL_SPEEDS = 'wheel_speeds'


@dataclass(frozen=True, slots=True)
class TorqueSample:
    """Transmission-input torque [N m] stamped ``stamp_ns`` [ns]."""

    stamp_ns: int
    torque_nm: float

    @property
    def values(self) -> tuple[float]:
        """The sample's value, as its message's fields: ``(torque_nm,)``."""
        return (self.torque_nm,)


@dataclass(frozen=True, slots=True)
class GearSample:
    """Gear index (1..N, 0 neutral, -1 reverse) stamped ``stamp_ns`` [ns]."""

    stamp_ns: int
    gear: int

    @property
    def values(self) -> tuple[int]:
        """The sample's value, as its message's fields: ``(gear,)``."""
        return (self.gear,)


@dataclass(frozen=True, slots=True)
class WheelSpeedSample:
    """Wheel speeds [rad/s], front_left, front_right, rear_left, rear_right, at ``stamp_ns``."""

    stamp_ns: int
    wheel_speeds_radps: WheelQuad

    @property
    def values(self) -> WheelQuad:
        """The sample's values, as its message's fields: front_left .. rear_right [rad/s]."""
        return self.wheel_speeds_radps


@dataclass(frozen=True, slots=True)
class EstimatorSettings:
    """How the estimator treats its inputs.

    Attributes:
        engine_torque_timeout_s: Largest age of the torque before the output is STALE [s].
        gear_timeout_s: Largest age of the gear [s].
        wheel_speeds_timeout_s: Largest age of the last accepted wheel speeds, used when the
            latest sample was rejected [s].
        fallback_torque_cap_nm: Cap published while STALE [N m]; 0 asks for no torque.
        max_abs_torque_nm: Largest plausible torque magnitude [N m].
        max_abs_wheel_speed_radps: Largest plausible wheel speed magnitude [rad/s].
        slip_speed_floor_mps: Lowest speed used as the slip denominator [m/s].
    """

    engine_torque_timeout_s: float = 0.5
    gear_timeout_s: float = 1.0
    wheel_speeds_timeout_s: float = 0.5
    fallback_torque_cap_nm: float = 0.0
    max_abs_torque_nm: float = 5000.0
    max_abs_wheel_speed_radps: float = 500.0
    slip_speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS

    def problems(self, prefix: str = 'estimator') -> list[str]:
        """Every invalid setting, one line each with its dotted name and allowed range."""
        found: list[str] = []
        for name in ('engine_torque_timeout_s', 'gear_timeout_s', 'wheel_speeds_timeout_s',
                     'max_abs_torque_nm', 'max_abs_wheel_speed_radps', 'slip_speed_floor_mps'):
            check_positive(found, f'{prefix}.{name}', getattr(self, name))
        if not math.isfinite(self.fallback_torque_cap_nm):
            found.append(f'{prefix}.fallback_torque_cap_nm = {self.fallback_torque_cap_nm!r}: '
                         'must be a finite number')
        return found


@dataclass(slots=True)
class InputStats:
    """Running counts of one input, for diagnostics.

    Attributes:
        received: Samples seen.
        rejected: Samples rejected.
        last_rejection: Why the last rejected sample was rejected ('' if none yet).
        latest_rejected: Whether the most recent sample was rejected.
        last_accepted_stamp_ns: Stamp of the last accepted sample, None before the first.
    """

    received: int = 0
    rejected: int = 0
    last_rejection: str = ''
    latest_rejected: bool = False
    last_accepted_stamp_ns: int | None = None

    def accept(self, stamp_ns: int) -> None:
        """Count an accepted sample."""
        self.received += 1
        self.latest_rejected = False
        self.last_accepted_stamp_ns = stamp_ns

    def reject(self, reason: str) -> None:
        """Count a rejected sample and remember why."""
        self.received += 1
        self.rejected += 1
        self.latest_rejected = True
        self.last_rejection = reason


@dataclass(frozen=True, slots=True)
class EstimatorOutput:
    """The estimator's answer to one wheel-speed sample.

    Attributes:
        record: What is published (:class:`~tract_estimator.runtime.outputs.OutputRecord`).
        reasons: Why the status is not OK, one phrase per input (empty when OK).
        estimate: The core's evaluation from the latest accepted inputs, with what the record
            does not carry (the binding constraint, the transmitted force).
    """

    record: OutputRecord
    reasons: tuple[str, ...]
    estimate: Estimate

    @property
    def status(self) -> Status:
        """The record's status."""
        return self.record.status


@dataclass(slots=True)
class _Latest:
    torque: TorqueSample | None = None
    gear: GearSample | None = None
    wheel_speeds: WheelSpeedSample | None = None


@dataclass(slots=True)
class Estimator:
    """The stateful estimator: feed it samples, get one output per wheel-speed sample.

    No method raises on bad data: a rejected sample is counted and reflected in the status.
    """

    params: TractionParams
    settings: EstimatorSettings = field(default_factory=EstimatorSettings)
    model: VehicleModel = field(init=False)
    stats: dict[InputName, InputStats] = field(init=False)
    _latest: _Latest = field(init=False)

    def __post_init__(self) -> None:
        """Build the vehicle model once and start with empty input statistics."""
        self.model = VehicleModel.from_params(self.params)
        self.stats = {name: InputStats() for name in InputName}
        self._latest = _Latest()

    def reconfigure(self, params: TractionParams,
                    settings: EstimatorSettings | None = None) -> None:
        """Switch to new (already validated) parameters; accepted inputs are kept.

        A gear the new drivetrain no longer has is dropped and counted as rejected, so the
        outputs are STALE until a valid gear arrives.
        """
        self.model = VehicleModel.from_params(params)
        self.params = params
        if settings is not None:
            self.settings = settings
        gear = self._latest.gear
        if gear is not None and gear.gear not in self.model.gears:
            self._latest.gear = None
            self.stats[InputName.GEAR].reject(
                f'{unknown_gear_message(gear.gear, params.drivetrain.gear_count)} '
                '(not in the new configuration)')

    def on_engine_torque(self, sample: TorqueSample) -> bool:
        """Take a torque sample; False when it was rejected."""
        stats = self.stats[InputName.ENGINE_TORQUE]
        limit = self.settings.max_abs_torque_nm
        if not math.isfinite(sample.torque_nm) or abs(sample.torque_nm) > limit:
            stats.reject(f'torque_nm = {sample.torque_nm!r}: must be finite, within '
                         f'+-{limit:g} N m')
            return False
        stats.accept(sample.stamp_ns)
        self._latest.torque = sample
        return True

    def on_gear(self, sample: GearSample) -> bool:
        """Take a gear sample; False when the drivetrain has no such gear."""
        stats = self.stats[InputName.GEAR]
        if sample.gear not in self.model.gears:
            stats.reject(unknown_gear_message(sample.gear, self.params.drivetrain.gear_count))
            return False
        stats.accept(sample.stamp_ns)
        self._latest.gear = sample
        return True

    def on_wheel_speeds(self, sample: WheelSpeedSample) -> EstimatorOutput:
        """Take a wheel-speed sample and evaluate the model: one output per call."""
        stats = self.stats[InputName.WHEEL_SPEEDS]
        limit = self.settings.max_abs_wheel_speed_radps
        bad = [speed for speed in sample.wheel_speeds_radps
               if not (math.isfinite(speed) and abs(speed) <= limit)]
        if bad:
            stats.reject(f'wheel speed {bad[0]!r}: must be finite, within +-{limit:g} rad/s')
        else:
            stats.accept(sample.stamp_ns)
            self._latest.wheel_speeds = sample
        return self._evaluate(sample.stamp_ns)

    def _evaluate(self, stamp_ns: int) -> EstimatorOutput:
        latest, settings = self._latest, self.settings
        stale: list[str] = []
        invalid: list[str] = []
        for name, last, timeout_s in (
                (InputName.ENGINE_TORQUE, latest.torque, settings.engine_torque_timeout_s),
                (InputName.GEAR, latest.gear, settings.gear_timeout_s),
                (InputName.WHEEL_SPEEDS, latest.wheel_speeds, settings.wheel_speeds_timeout_s)):
            if last is None:
                stale.append(f'{name}: none received yet')
            elif (stamp_ns - last.stamp_ns) * 1e-9 > timeout_s:
                stale.append(f'{name}: {(stamp_ns - last.stamp_ns) * 1e-9:.3f} s old, '
                             f'timeout {timeout_s:g} s')
            if self.stats[name].latest_rejected:
                invalid.append(f'{name}: {self.stats[name].last_rejection}')
        torque = latest.torque.torque_nm if latest.torque else 0.0
        gear = latest.gear.gear if latest.gear else 0
        speeds = latest.wheel_speeds.wheel_speeds_radps if latest.wheel_speeds else (
            0.0, 0.0, 0.0, 0.0)
        mu = self.model.friction_coefficient
        estimate = evaluate(self.model, engine_torque_nm=torque, gear=gear,
                            wheel_speeds_radps=speeds, friction_coefficient=mu,
                            slip_speed_floor_mps=settings.slip_speed_floor_mps)
        if stale:
            status, reasons = Status.STALE, (*stale, *invalid)
            cap = settings.fallback_torque_cap_nm
        elif invalid:
            status, reasons, cap = Status.INVALID, tuple(invalid), estimate.torque_cap_nm
        else:
            status, reasons, cap = Status.OK, (), estimate.torque_cap_nm
        record = OutputRecord(
            stamp_ns=stamp_ns, status=status, wheel_loads_n=estimate.loads.as_tuple(),
            drive_force_n=estimate.drive_force_n, traction_limit_n=estimate.limit.force_n,
            margin=estimate.margin, speed_mps=estimate.speed_mps, accel_mps2=estimate.accel_mps2,
            friction_coefficient=mu, slip_ratio=estimate.slip_ratio, torque_cap_nm=cap,
            cap_active=torque > cap, engine_torque_nm=torque, gear=gear)
        return EstimatorOutput(record=record, reasons=reasons, estimate=estimate)
