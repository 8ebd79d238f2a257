"""Input bookkeeping, validation and status around :func:`tract_estimator.core.estimate.evaluate`.

Timing: every sample carries ``stamp_ns``, the header stamp of its message (the caller
substitutes the receipt time when a publisher leaves the stamp at zero). An input is stale when
its last accepted sample is older than its timeout *at the stamp of the wheel-speed sample being
processed*. Judging age by stamps rather than by arrival makes offline replay and the live node
agree exactly, whatever the transport delay. Samples from the future and clock jumps are handled
as :mod:`tract_estimator.runtime.timing` describes: a torque or gear stamped more than
``max_future_s`` ahead of the newest wheel speeds is rejected, and when the wheel-speed stamps go
back by more than that, accepted samples stamped ahead of the new time are dropped (and the
friction estimate starts again from its prior).

Status of each output, in order of precedence:

* ``STALE``: an input has not arrived yet, or its last accepted value is older than its timeout.
  The estimate is still computed from the last accepted values (torque 0 and neutral before the
  first ones), but the published cap is ``fallback_torque_cap_nm``.
* ``INVALID``: the latest sample of some input was rejected (non-finite, out of range, a gear the
  drivetrain does not have, stamped too far ahead). The last accepted value stays in use until
  its timeout. Also when a published value came out non-finite
  (:func:`~tract_estimator.runtime.finite.non_finite_values`): then the cap is the fallback.
* ``OK``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.driveline import unknown_gear_message
from tract_estimator.core.estimate import Estimate, Kinematics, evaluate, kinematics
from tract_estimator.core.friction import (
    FrictionMode,
    FrictionSettings,
    FrictionSource,
    FrictionState,
    WheelEvidence,
    initial_state,
    update_friction,
)
from tract_estimator.core.loads import wheel_loads
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.observer import ObserverState, observe
from tract_estimator.core.params import TractionParams
from tract_estimator.core.pitch import PitchState, pitch_step
from tract_estimator.core.ranges import ESTIMATOR_RANGES, check
from tract_estimator.core.slip import DEFAULT_SLIP_SPEED_FLOOR_MPS
from tract_estimator.runtime.finite import all_published_finite, is_finite, non_finite_values
from tract_estimator.runtime.outputs import OutputRecord, Status, WheelQuad
from tract_estimator.runtime.timing import StampClock, tolerance_ns


class InputName(StrEnum):
    """The three inputs, named as their topics."""

    ENGINE_TORQUE = 'engine_torque'
    GEAR = 'gear'
    WHEEL_SPEEDS = 'wheel_speeds'


# Enum members as constants of the compiled module (the members are attributes of classes of
# plain Python, looked up at each use otherwise).
_ENGINE_TORQUE: Final = InputName.ENGINE_TORQUE
_GEAR: Final = InputName.GEAR
_WHEEL_SPEEDS: Final = InputName.WHEEL_SPEEDS
_OK: Final = Status.OK
_STALE: Final = Status.STALE
_INVALID: Final = Status.INVALID
_ONLINE: Final = FrictionMode.ONLINE
_PRIOR: Final = FrictionSource.PRIOR


@dataclass(slots=True)
class TorqueSample:
    """Transmission-input torque [N m] stamped ``stamp_ns`` [ns]."""

    stamp_ns: Final[int]
    torque_nm: Final[float]

    def __init__(self, stamp_ns: int, torque_nm: float) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.stamp_ns = stamp_ns
        self.torque_nm = torque_nm

    @property
    def values(self) -> tuple[float]:
        """The sample's value, as its message's fields: ``(torque_nm,)``."""
        return (self.torque_nm,)


@dataclass(slots=True)
class GearSample:
    """Gear index (1..N, 0 neutral, -1 reverse) stamped ``stamp_ns`` [ns]."""

    stamp_ns: Final[int]
    gear: Final[int]

    def __init__(self, stamp_ns: int, gear: int) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.stamp_ns = stamp_ns
        self.gear = gear

    @property
    def values(self) -> tuple[int]:
        """The sample's value, as its message's fields: ``(gear,)``."""
        return (self.gear,)


@dataclass(slots=True)
class WheelSpeedSample:
    """Wheel speeds [rad/s], front_left, front_right, rear_left, rear_right, at ``stamp_ns``."""

    stamp_ns: Final[int]
    wheel_speeds_radps: Final[WheelQuad]

    def __init__(self, stamp_ns: int, wheel_speeds_radps: WheelQuad) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.stamp_ns = stamp_ns
        self.wheel_speeds_radps = wheel_speeds_radps

    @property
    def values(self) -> WheelQuad:
        """The sample's values, as its message's fields: front_left .. rear_right [rad/s]."""
        return self.wheel_speeds_radps


@dataclass(frozen=True, slots=True)
class InputRejection:
    """An input message that gave no usable sample (a joint missing, a gear code not listed).

    The estimator counts it as a rejected sample of ``name`` (:meth:`Estimator.on_rejected`),
    so the outputs are INVALID until the next accepted one, as for an implausible value.

    Attributes:
        name: Which input.
        stamp_ns: The message's stamp [ns], as a sample of it would have.
        reason: Why, naming the field or parameter and what was expected.
    """

    name: InputName
    stamp_ns: int
    reason: str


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
        max_future_s: How far a torque or gear stamp may lead the newest wheel-speed stamp,
            and how far wheel-speed stamps may step back before it is a clock jump [s].
        friction: The tire-force observer and the friction estimate (``estimator.friction.*``).
    """

    engine_torque_timeout_s: float = 0.5
    gear_timeout_s: float = 1.0
    wheel_speeds_timeout_s: float = 0.5
    fallback_torque_cap_nm: float = 0.0
    max_abs_torque_nm: float = 5000.0
    max_abs_wheel_speed_radps: float = 500.0
    slip_speed_floor_mps: float = DEFAULT_SLIP_SPEED_FLOOR_MPS
    max_future_s: float = 0.5
    friction: FrictionSettings = field(default_factory=FrictionSettings)

    def problems(self, prefix: str = 'estimator') -> list[str]:
        """Every setting outside its range (``core.ranges.ESTIMATOR_RANGES``), one line each."""
        found: list[str] = []
        for name in ESTIMATOR_RANGES:
            check(found, ESTIMATOR_RANGES, prefix, name, getattr(self, name))
        found.extend(self.friction.problems(f'{prefix}.friction'))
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


@dataclass(slots=True)
class EstimatorOutput:
    """The estimator's answer to one wheel-speed sample.

    Attributes:
        record: What is published (:class:`~tract_estimator.runtime.outputs.OutputRecord`).
        reasons: Why the status is not OK, one phrase per input (empty when OK).
        estimate: The core's evaluation from the latest accepted inputs, with what the record
            does not carry (the binding constraint, the transmitted force).
    """

    record: Final[OutputRecord]
    reasons: Final[tuple[str, ...]]
    estimate: Final[Estimate]

    def __init__(self, record: OutputRecord, reasons: tuple[str, ...], estimate: Estimate) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.record = record
        self.reasons = reasons
        self.estimate = estimate

    @property
    def status(self) -> Status:
        """The record's status."""
        return self.record.status


@dataclass(slots=True)
class _Latest:
    torque: TorqueSample | None = None
    gear: GearSample | None = None
    wheel_speeds: WheelSpeedSample | None = None


def _evidence(driven: bool, sense: int, load_n: float, slip: float,
              raw_force_n: float) -> WheelEvidence | None:
    """What one wheel shows in the drive direction ``sense``; None when it cannot show it."""
    if not driven or sense == 0 or load_n <= 0.0:
        return None
    return WheelEvidence(slip=sense * slip, force_ratio=sense * raw_force_n / load_n)


def _implausible(speed: float, limit: float) -> bool:
    """Whether a wheel speed [rad/s] is not finite or beyond +-``limit``."""
    return not (is_finite(speed) and abs(speed) <= limit)


@dataclass(slots=True)
class Estimator:
    """The stateful estimator: feed it samples, get one output per wheel-speed sample.

    No method raises on bad data: a rejected sample is counted and reflected in the status.
    """

    params: TractionParams
    settings: EstimatorSettings = field(default_factory=EstimatorSettings)
    model: VehicleModel = field(init=False)
    stats: dict[InputName, InputStats] = field(init=False)
    clock: StampClock = field(init=False)
    _latest: _Latest = field(init=False)
    _dropped: dict[InputName, str] = field(init=False)
    _observer: ObserverState | None = field(init=False)
    _friction: FrictionState = field(init=False)
    _pitch: PitchState | None = field(init=False)
    _pitch_stamp_ns: int = field(init=False)
    _limit_settings: EstimatorSettings | None = field(init=False)
    _limit_ns: int = field(init=False)
    _observer_force_n: float = field(init=False)

    def __post_init__(self) -> None:
        """Build the vehicle model once and start with empty input statistics."""
        self.model = VehicleModel.from_params(self.params)
        self.stats = {name: InputStats() for name in InputName}
        self.clock = StampClock()
        self._latest = _Latest()
        self._dropped = {}
        self._limit_settings, self._limit_ns = None, 0
        self._observer_force_n = 0.0
        self._restart_friction()

    def _restart_friction(self) -> None:
        """Forget the observer, the friction evidence and the pitch: back to the prior."""
        self._observer = None
        self._friction = initial_state(self.model.friction_coefficient, self.settings.friction)
        self._pitch = None
        self._pitch_stamp_ns = 0

    def _future_limit_ns(self) -> int:
        """``tolerance_ns(settings.max_future_s)``, computed once per settings object."""
        settings = self.settings
        if settings is not self._limit_settings:
            self._limit_settings = settings
            self._limit_ns = tolerance_ns(settings.max_future_s)
        return self._limit_ns

    @property
    def friction(self) -> FrictionState:
        """The friction estimate's state after the last wheel-speed sample."""
        return self._friction

    def reconfigure(self, params: TractionParams,
                    settings: EstimatorSettings | None = None) -> None:
        """Switch to new (already validated) parameters; accepted inputs are kept.

        A gear the new drivetrain no longer has is dropped and counted as rejected, so the
        outputs are STALE until a valid gear arrives. The friction estimate starts again from
        the (new) prior.
        """
        self.model = VehicleModel.from_params(params)
        self.params = params
        if settings is not None:
            self.settings = settings
        self._restart_friction()
        gear = self._latest.gear
        if gear is not None and gear.gear not in self.model.gears:
            self._latest.gear = None
            self._dropped.pop(_GEAR, None)
            self.stats[_GEAR].reject(
                f'{unknown_gear_message(gear.gear, params.drivetrain.gear_count)} '
                '(not in the new configuration)')

    def on_engine_torque(self, sample: TorqueSample) -> bool:
        """Take a torque sample; False when it was rejected."""
        stats = self.stats[_ENGINE_TORQUE]
        limit = self.settings.max_abs_torque_nm
        if not is_finite(sample.torque_nm) or abs(sample.torque_nm) > limit:
            stats.reject(f'torque_nm = {sample.torque_nm!r}: must be finite, within '
                         f'+-{limit:g} N m')
            return False
        if ahead := self.clock.future_problem(sample.stamp_ns, self.settings.max_future_s,
                                              limit_ns=self._future_limit_ns()):
            stats.reject(ahead)
            return False
        stats.accept(sample.stamp_ns)
        self._latest.torque = sample
        return True

    def on_gear(self, sample: GearSample) -> bool:
        """Take a gear sample; False when the drivetrain has no such gear."""
        stats = self.stats[_GEAR]
        if sample.gear not in self.model.gears:
            stats.reject(unknown_gear_message(sample.gear, self.params.drivetrain.gear_count))
            return False
        if ahead := self.clock.future_problem(sample.stamp_ns, self.settings.max_future_s,
                                              limit_ns=self._future_limit_ns()):
            stats.reject(ahead)
            return False
        stats.accept(sample.stamp_ns)
        self._latest.gear = sample
        return True

    def on_wheel_speeds(self, sample: WheelSpeedSample) -> EstimatorOutput:
        """Take a wheel-speed sample and evaluate the model: one output per call."""
        if why := self.clock.advance(sample.stamp_ns, self.settings.max_future_s,
                                     limit_ns=self._future_limit_ns()):
            self._drop_ahead_of(sample.stamp_ns, why)
        stats = self.stats[_WHEEL_SPEEDS]
        limit = self.settings.max_abs_wheel_speed_radps
        # The four speeds by name: iterating the compiled sample's tuple would box it first.
        front_left, front_right, rear_left, rear_right = sample.wheel_speeds_radps
        if (_implausible(front_left, limit) or _implausible(front_right, limit)
                or _implausible(rear_left, limit) or _implausible(rear_right, limit)):
            bad = [speed for speed in sample.wheel_speeds_radps if _implausible(speed, limit)]
            stats.reject(f'wheel speed {bad[0]!r}: must be finite, within +-{limit:g} rad/s')
        else:
            stats.accept(sample.stamp_ns)
            self._latest.wheel_speeds = sample
        return self._evaluate(sample.stamp_ns)

    def on_input(self, item: TorqueSample | GearSample | WheelSpeedSample | InputRejection,
                 ) -> EstimatorOutput | None:
        """Take a sample or rejection of any input; the output for wheel speeds, else None."""
        if isinstance(item, WheelSpeedSample):
            return self.on_wheel_speeds(item)
        if isinstance(item, TorqueSample):
            self.on_engine_torque(item)
        elif isinstance(item, GearSample):
            self.on_gear(item)
        else:
            return self.on_rejected(item)
        return None

    def on_rejected(self, rejection: InputRejection) -> EstimatorOutput | None:
        """Count an input message that gave no sample; for wheel speeds, still one output.

        The last accepted value of the input stays in use until its timeout; the output of a
        rejected wheel-speed message is INVALID (or STALE), like that of an implausible one.
        """
        if rejection.name is not _WHEEL_SPEEDS:
            self.stats[rejection.name].reject(rejection.reason)
            return None
        # Its stamp moves the estimator's clock as any wheel-speed sample's does.
        if why := self.clock.advance(rejection.stamp_ns, self.settings.max_future_s):
            self._drop_ahead_of(rejection.stamp_ns, why)
        self.stats[rejection.name].reject(rejection.reason)
        return self._evaluate(rejection.stamp_ns)

    def _drop_ahead_of(self, stamp_ns: int, why: str) -> None:
        """Forget accepted samples stamped more than the tolerance after ``stamp_ns``.

        After a clock jump (not at the first wheel speeds) the friction estimate restarts too:
        its evidence belongs to the other time line.
        """
        latest, limit_ns = self._latest, tolerance_ns(self.settings.max_future_s)
        for name, attribute in (('engine_torque', 'torque'), ('gear', 'gear'),
                                ('wheel_speeds', 'wheel_speeds')):
            sample = getattr(latest, attribute)
            if sample is not None and sample.stamp_ns - stamp_ns > limit_ns:
                setattr(latest, attribute, None)
                self._dropped[InputName(name)] = (
                    f'{name}: dropped, stamped {(sample.stamp_ns - stamp_ns) * 1e-9:.3f} s '
                    f'after the wheel speeds ({why})')
        if self.clock.jumps:
            self._restart_friction()

    def _observe(self, stamp_ns: int, torque: float, speeds: WheelQuad,
                 state: Kinematics) -> tuple[float, float] | None:
        """Advance the observer and the friction estimate for one wheel-speed sample.

        Returns the driven wheels' observed ground force [N] and the force ratio of the most
        used driven axle; None while the observer has no derivative yet.
        """
        model, friction_settings = self.model, self.settings.friction
        driven = model.driven_wheels
        observer = self._observer
        magnitude = abs(state.speed_mps)
        # The previous state's driven force, as computed for it at the previous sample.
        previous_force = self._observer_force_n if (
            observer is not None and observer.primed) else 0.0
        split_loads = wheel_loads(model, previous_force, direction=state.travel,
                                  speed_mps=magnitude).as_tuple()
        observer = self._observer = observe(
            model, observer, stamp_ns=stamp_ns, wheel_speeds_radps=speeds,
            engine_torque_nm=torque, gear=state.gear, loads_n=split_loads,
            time_constant_s=friction_settings.time_constant_s,
            max_gap_s=friction_settings.max_gap_s)
        if not observer.primed:
            return None
        force = self._observer_force_n = observer.driven_force_n(driven)
        # The normal loads the tires carry now: the body's, when it pitches.
        body = self._pitch
        load_force = body.force_n if body is not None and (
            model.pitch_frequency_hz > 0.0) else force
        loads = wheel_loads(model, load_force, direction=state.travel,
                            speed_mps=magnitude).as_tuple()
        # The drive direction: the gear's while the engine drives, the other while it brakes.
        sense = state.gear.direction if torque >= 0.0 else -state.gear.direction
        # Wheel by wheel, by name: an index into the compiled tuples would box them each time.
        driven_fl, driven_fr, driven_rl, driven_rr = driven
        load_fl, load_fr, load_rl, load_rr = loads
        slip_fl, slip_fr, slip_rl, slip_rr = state.slip_ratio
        raw_fl, raw_fr, raw_rl, raw_rr = observer.raw_forces_n
        evidence = (_evidence(driven_fl, sense, load_fl, slip_fl, raw_fl),
                    _evidence(driven_fr, sense, load_fr, slip_fr, raw_fr),
                    _evidence(driven_rl, sense, load_rl, slip_rl, raw_rl),
                    _evidence(driven_rr, sense, load_rr, slip_rr, raw_rr))
        force_fl, force_fr, force_rl, force_rr = observer.forces_n
        used = 0.0
        axle_load = load_fl + load_fr
        if driven_fl and axle_load > 0.0:
            used = max(used, abs(force_fl + force_fr) / axle_load)
        axle_load = load_rl + load_rr
        if driven_rl and axle_load > 0.0:
            used = max(used, abs(force_rl + force_rr) / axle_load)
        self._friction = update_friction(
            self._friction, friction_settings, prior=model.friction_coefficient,
            dt=observer.dt_s, evidence=evidence,
            utilization=used / self._friction.friction_coefficient,
            distance_m=magnitude * observer.dt_s)
        return force, used

    def _body_loads(self, stamp_ns: int, estimate: Estimate,
                    state: Kinematics) -> WheelQuad:
        """The published loads: the estimate's, through the body's pitch mode when it has one.

        The mode starts afresh at the first sample and after a gap of more than
        ``estimator.friction.max_gap_s``.
        """
        model = self.model
        if model.pitch_frequency_hz <= 0.0:
            return estimate.loads.as_tuple()
        dt = (stamp_ns - self._pitch_stamp_ns) * 1e-9
        body = self._pitch
        if body is None or not 0.0 < dt <= self.settings.friction.max_gap_s:
            body = PitchState.at_rest(estimate.transmitted_force_n)
        else:
            body = pitch_step(body, estimate.transmitted_force_n, dt,
                              frequency_hz=model.pitch_frequency_hz,
                              damping_ratio=model.pitch_damping_ratio)
        self._pitch, self._pitch_stamp_ns = body, stamp_ns
        return wheel_loads(model, body.force_n, direction=state.travel,
                           speed_mps=abs(state.speed_mps)).as_tuple()

    def _check_input(self, name: InputName,
                     last: TorqueSample | GearSample | WheelSpeedSample | None,
                     timeout_s: float, stamp_ns: int, stale: list[str],
                     invalid: list[str]) -> None:
        """Why input ``name`` is stale or invalid at ``stamp_ns``, appended to the lists."""
        if last is None:
            stale.append(self._dropped.get(name, f'{name}: none received yet'))
        elif (stamp_ns - last.stamp_ns) * 1e-9 > timeout_s:
            stale.append(f'{name}: {(stamp_ns - last.stamp_ns) * 1e-9:.3f} s old, '
                         f'timeout {timeout_s:g} s')
        stats = self.stats[name]
        if stats.latest_rejected:
            invalid.append(f'{name}: {stats.last_rejection}')

    def _evaluate(self, stamp_ns: int) -> EstimatorOutput:
        latest, settings = self._latest, self.settings
        stale: list[str] = []
        invalid: list[str] = []
        # One call per input, in this order (a loop over a tuple of them would box each
        # timeout and build four tuples per sample in the compiled module).
        self._check_input(_ENGINE_TORQUE, latest.torque,
                          settings.engine_torque_timeout_s, stamp_ns, stale, invalid)
        self._check_input(_GEAR, latest.gear, settings.gear_timeout_s, stamp_ns,
                          stale, invalid)
        self._check_input(_WHEEL_SPEEDS, latest.wheel_speeds,
                          settings.wheel_speeds_timeout_s, stamp_ns, stale, invalid)
        torque = latest.torque.torque_nm if latest.torque else 0.0
        gear = latest.gear.gear if latest.gear else 0
        speeds = latest.wheel_speeds.wheel_speeds_radps if latest.wheel_speeds else (
            0.0, 0.0, 0.0, 0.0)
        model = self.model
        state = kinematics(model, engine_torque_nm=torque, gear=gear,
                           wheel_speeds_radps=speeds,
                           slip_speed_floor_mps=settings.slip_speed_floor_mps)
        observed: tuple[float, float] | None = None
        if stale or self.stats[_WHEEL_SPEEDS].latest_rejected:
            # No derivative across a gap, nor from inputs that are not current.
            self._observer = None
        else:
            observed = self._observe(stamp_ns, torque, speeds, state)
        friction = self._friction
        online = settings.friction.mode is _ONLINE
        mu = friction.friction_coefficient if online else model.friction_coefficient
        past_peak = online and friction.past_peak and observed is not None
        estimate = evaluate(model, engine_torque_nm=torque, gear=gear,
                            wheel_speeds_radps=speeds, friction_coefficient=mu,
                            slip_speed_floor_mps=settings.slip_speed_floor_mps, state=state,
                            observed_force_n=observed[0] if past_peak and observed else None)
        loads = self._body_loads(stamp_ns, estimate, state)
        friction_std = friction.friction_std if online else 0.0
        utilization = observed[1] / mu if observed is not None else 0.0
        # A value the physics could not bound is no estimate: never OK, never its cap.
        published = (mu, friction_std, friction.lower_bound, utilization)
        not_finite = '' if all_published_finite(estimate, gear, loads, published) else (
            non_finite_values(estimate, gear, loads=loads, friction=published))
        if not_finite:
            invalid.append(f'outputs: {not_finite} not finite')
        if stale:
            status, reasons = _STALE, (*stale, *invalid)
            cap = settings.fallback_torque_cap_nm
        elif invalid:
            status, reasons = _INVALID, tuple(invalid)
            cap = settings.fallback_torque_cap_nm if not_finite else estimate.torque_cap_nm
        else:
            status, reasons, cap = _OK, (), estimate.torque_cap_nm
        record = OutputRecord(
            stamp_ns=stamp_ns, status=status, wheel_loads_n=loads,
            drive_force_n=estimate.drive_force_n, traction_limit_n=estimate.limit.force_n,
            margin=estimate.margin, speed_mps=estimate.speed_mps, accel_mps2=estimate.accel_mps2,
            friction_coefficient=mu, slip_ratio=estimate.slip_ratio, torque_cap_nm=cap,
            cap_active=torque > cap, engine_torque_nm=torque, gear=gear,
            friction_std=friction_std, friction_lower_bound=friction.lower_bound,
            friction_utilization=utilization,
            friction_source=friction.source if online else _PRIOR)
        return EstimatorOutput(record=record, reasons=reasons, estimate=estimate)


register_pickling(globals())
