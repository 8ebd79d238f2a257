"""Online estimate of the road's peak friction from what the driven tires are seen to do.

Per driven wheel the estimator takes the observed ground force ``F_x`` (:mod:`observer`), the
normal load ``F_z`` (:mod:`loads`, at the observed force) and the slip ``s`` in the drive
direction, and forms the force ratio ``m = F_x / F_z``. Three kinds of evidence, in the order
they override each other:

1. **Past the peak** (source PEAK). A tire whose slip grows while its force ratio stops rising
   has passed the top of its force-slip curve: with ``s`` and ``m`` through the same low-pass
   (so they share one lag), the trend of each is the difference between a fast and a slow
   filter, and the wheel counts as past its peak when ``s`` rises by more than
   ``slope_slip_rise`` while ``m`` does not rise (``dm/ds <= 0``), or when ``s`` exceeds
   ``peak_slip`` whatever ``m`` does. While past the peak the tire passes at most its peak
   ratio and at least its sliding one, so the estimate follows the ratio it shows: first
   downwards for ``settle_s`` (a sudden drop of friction reaches the filtered ratio with the
   filter's lag), then the largest ratio shown since. When the slip falls back below the slip
   at which the episode's ratio was highest, the tire is back on the stable side of its curve
   and the episode ends; the identified value stays.
2. **Lower bound** (source LOWER_BOUND). Whatever the tire does, it passes no more than its
   peak: the largest ratio shown recently, remembered with time constant
   ``lower_bound_memory_s``, is a lower bound the estimate never goes below. The ratio goes
   through a second, slower low-pass (``lower_bound_time_constant_s``) first, so that a
   transient of the observer cannot raise it. A spin episode clears it: what the tires held
   before a spin says nothing about the road they spin on.
3. **Prior** (source PRIOR). With nothing to go on the estimate is the configured
   ``road.friction_coefficient``. While the tires are barely used (utilization below
   ``relax_below_utilization``), an identified value relaxes back to the prior with time
   constant ``relaxation_time_s``: a road is not slippery for ever, and a spin would find out
   again. It never rises above the larger of the prior and what the lower bound shows.

The standard deviation reported is ``prior_std`` for the prior, ``peak_relative_std`` times
the estimate once identified, blending back as the estimate relaxes.

Everything here is a pure function of the previous :class:`FrictionState`; the runtime
Estimator keeps the state. See ``docs/friction.md`` for the method, its parameters and its
measured accuracy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum, StrEnum
from typing import Final

from tract_estimator.compiled import register_pickling
from tract_estimator.core.params import MAX_FRICTION_COEFFICIENT, check_range

WheelQuad = tuple[float, float, float, float]

MIN_FRICTION_COEFFICIENT: Final = 0.02
"""Lowest estimate the online estimator publishes: below glare ice (~0.05)."""
_MAX_FRICTION_COEFFICIENT: Final = MAX_FRICTION_COEFFICIENT
"""``core.params.MAX_FRICTION_COEFFICIENT`` as a constant of the compiled module (core.params is
plain Python, whose names the compiled code would look up per sample)."""


class FrictionMode(StrEnum):
    """How the estimator chooses the friction coefficient it uses."""

    ONLINE = 'online'
    """Estimated from the tires' forces and slips; ``road.friction_coefficient`` is the prior."""
    FIXED = 'fixed'
    """Always ``road.friction_coefficient``, as before the online estimate existed."""


class FrictionSource(IntEnum):
    """What the estimate rests on; values are those of ``FrictionEstimate.msg``."""

    PRIOR = 0
    LOWER_BOUND = 1
    PEAK = 2


# The members as constants of the compiled module (an enum's members are attributes of a class
# of plain Python, looked up at each use otherwise).
_PRIOR: Final = FrictionSource.PRIOR
_LOWER_BOUND: Final = FrictionSource.LOWER_BOUND
_PEAK: Final = FrictionSource.PEAK


@dataclass(frozen=True, slots=True)
class FrictionSettings:
    """Tuning of the observer and the friction estimate (``estimator.friction.*``).

    Attributes:
        mode: ``online`` or ``fixed``.
        time_constant_s: Low-pass time constant of the observed forces and of the fast
            filter of slip and force ratio that detects the peak [s].
        identification_time_constant_s: Low-pass of the force ratio an episode identifies the
            peak from [s]: short, so that a sudden drop of friction shows at once.
        lower_bound_time_constant_s: Further low-pass of the ratio feeding the lower bound [s].
        lower_bound_memory_s: Time constant over which a shown ratio is forgotten [s].
        peak_memory_s: Time constant over which a spinning tire's identified peak falls to
            the ratio it still shows [s].
        slope_slip_rise: Least rise of the slip (the identification filter's over the trend
            filter's, or since the run-up's largest ratio) that can mark the peak as passed.
        peak_slip_growth: Relative growth of the slip since the run-up showed its largest
            force ratio that marks the peak as passed, the ratio not having risen since.
        min_peak_slip: Slip below which a tire is never taken as past its peak.
        peak_slip: Slip above which a tire is taken as past its peak whatever its force does.
        settle_s: Time after a tire passes its peak during which the estimate only falls [s].
        detection_hold_s: How long the signs of a passed peak must hold, counting the
            interval before the first sample that shows them [s].
        peak_reserve: Share of an identified peak kept in reserve: the estimate the limit and
            cap use is the identified peak times ``1 - peak_reserve``, so that a cap at it
            holds the tire on the stable side of its force-slip curve (at the peak itself the
            slightest excess runs the wheel away).
        relax_below_utilization: Utilization below which the tires count as unexcited.
        relaxation_hold_m: Distance the vehicle travels with unexcited tires after the last
            evidence before the estimate starts to relax [m]: a slippery patch of road is
            rarely shorter.
        relaxation_time_s: Time constant of the return to the prior while unexcited [s].
        prior_std: 1-sigma of the prior (``road.friction_coefficient``).
        peak_relative_std: 1-sigma of an identified peak, relative to it.
        max_gap_s: Longest gap between wheel-speed samples the observer bridges [s].
    """

    mode: FrictionMode = FrictionMode.ONLINE
    time_constant_s: float = 0.02
    identification_time_constant_s: float = 0.002
    lower_bound_time_constant_s: float = 0.05
    lower_bound_memory_s: float = 2.0
    peak_memory_s: float = 30.0
    slope_slip_rise: float = 0.01
    peak_slip_growth: float = 0.2
    min_peak_slip: float = 0.05
    peak_slip: float = 0.35
    settle_s: float = 0.015
    detection_hold_s: float = 0.015
    peak_reserve: float = 0.05
    relax_below_utilization: float = 0.3
    relaxation_hold_m: float = 50.0
    relaxation_time_s: float = 5.0
    prior_std: float = 0.15
    peak_relative_std: float = 0.1
    max_gap_s: float = 0.25

    def problems(self, prefix: str = 'estimator.friction') -> list[str]:
        """Every invalid setting, one line each with its dotted name and allowed range."""
        found: list[str] = []
        if not isinstance(self.mode, FrictionMode):
            allowed = ' | '.join(member.value for member in FrictionMode)
            found.append(f'{prefix}.mode = {self.mode!r}: must be one of {allowed}')
        for name, low, high in SETTING_RANGES:
            check_range(found, f'{prefix}.{name}', getattr(self, name), low, high)
        if self.identification_time_constant_s >= self.time_constant_s:
            found.append(f'{prefix}.identification_time_constant_s = '
                         f'{self.identification_time_constant_s!r}: must be smaller than '
                         f'{prefix}.time_constant_s ({self.time_constant_s!r})')
        if self.peak_slip <= self.min_peak_slip:
            found.append(f'{prefix}.peak_slip = {self.peak_slip!r}: must be larger than '
                         f'{prefix}.min_peak_slip ({self.min_peak_slip!r})')
        return found


SETTING_RANGES: Final[tuple[tuple[str, float, float], ...]] = (
    ('time_constant_s', 0.001, 1.0),
    ('identification_time_constant_s', 0.0001, 1.0),
    ('lower_bound_time_constant_s', 0.001, 5.0),
    ('lower_bound_memory_s', 0.01, 3600.0),
    ('peak_memory_s', 0.01, 3600.0),
    ('slope_slip_rise', 0.0001, 1.0),
    ('peak_slip_growth', 0.0, 10.0),
    ('min_peak_slip', 0.0, 1.0),
    ('peak_slip', 0.01, 10.0),
    ('settle_s', 0.0, 5.0),
    ('detection_hold_s', 0.0, 1.0),
    ('peak_reserve', 0.0, 0.5),
    ('relax_below_utilization', 0.0, 1.0),
    ('relaxation_hold_m', 0.0, 100000.0),
    ('relaxation_time_s', 0.01, 3600.0),
    ('prior_std', 0.0, 2.0),
    ('peak_relative_std', 0.0, 1.0),
    ('max_gap_s', 0.001, 10.0),
)
"""Closed range of every numeric :class:`FrictionSettings` field: (name, low, high)."""


@dataclass(slots=True)
class WheelEvidence:
    """What one wheel shows at one sample (inputs of :func:`update_friction`).

    Attributes:
        slip: Slip in the drive direction (positive while the wheel spins up under drive,
            and while it locks up under engine braking).
        force_ratio: Ground force in the drive direction over the normal load, unfiltered
            (the observer's interval mean).
    """

    slip: Final[float]
    force_ratio: Final[float]

    def __init__(self, slip: float, force_ratio: float) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.slip = slip
        self.force_ratio = force_ratio


@dataclass(slots=True)
class WheelTrack:
    """One wheel's filtered signals, their noise, its slip run-up and its spin episode.

    Attributes:
        slip: Slip through the identification low-pass.
        slip_fast: Slip through the (slower) trend low-pass ``time_constant_s``.
        ratio: Force ratio through the identification low-pass (made slower when the ratio is
            noisy, see :data:`NOISE_TARGET`).
        ratio_fast: Force ratio through the trend low-pass.
        raw: The last two raw ``(slip, ratio)`` samples, newest first, for the noise.
        slip_noise: Variance of the slip's sample-to-sample noise (second differences).
        ratio_noise: Variance of the force ratio's noise, likewise.
        runup_samples: Consecutive samples over which the slip has risen (0 when it has not).
        runup_ratio: Largest ratio of the run-up, its first sample left out (that one may
            straddle a sudden change of the road); 0 before the second sample.
        runup_slip: The slip at which the run-up showed ``runup_ratio``.
        pending_s: How long the signs of a passed peak have held without a break [s]; the
            wheel counts as past its peak once they held ``detection_hold_s``.
        pending_low: The lowest ratio shown meanwhile.
        pending_high: The highest ratio shown meanwhile.
        past_peak: Whether the wheel is past its peak now.
        episode_s: Time since it passed its peak [s] (meaningful while ``past_peak``).
        episode_ratio: The ratio the episode has identified.
        settling: Whether the episode is in its settle (it started without a run-up, on a
            sudden drop of the road's friction, and its first ratios may straddle the old
            road): the estimate is the lowest ratio shown meanwhile.
        settle_high: The highest ratio shown during the settle.
        best_ratio: The largest ratio the episode showed.
        best_slip: The slip at which it did.
    """

    slip: Final[float]
    slip_fast: Final[float]
    ratio: Final[float]
    ratio_fast: Final[float]
    raw: Final[tuple[tuple[float, float], tuple[float, float]]]
    slip_noise: Final[float]
    ratio_noise: Final[float]
    runup_samples: Final[int]
    runup_ratio: Final[float]
    runup_slip: Final[float]
    pending_s: Final[float]
    pending_low: Final[float]
    pending_high: Final[float]
    past_peak: Final[bool]
    episode_s: Final[float]
    episode_ratio: Final[float]
    settling: Final[bool]
    settle_high: Final[float]
    best_ratio: Final[float]
    best_slip: Final[float]

    def __init__(self, slip: float = 0.0, slip_fast: float = 0.0, ratio: float = 0.0,
                 ratio_fast: float = 0.0,
                 raw: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0)),
                 slip_noise: float = 0.0, ratio_noise: float = 0.0, runup_samples: int = 0,
                 runup_ratio: float = 0.0, runup_slip: float = 0.0, pending_s: float = 0.0,
                 pending_low: float = 0.0, pending_high: float = 0.0, past_peak: bool = False,
                 episode_s: float = 0.0, episode_ratio: float = 0.0, settling: bool = False,
                 settle_high: float = 0.0, best_ratio: float = 0.0,
                 best_slip: float = 0.0) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.slip = slip
        self.slip_fast = slip_fast
        self.ratio = ratio
        self.ratio_fast = ratio_fast
        self.raw = raw
        self.slip_noise = slip_noise
        self.ratio_noise = ratio_noise
        self.runup_samples = runup_samples
        self.runup_ratio = runup_ratio
        self.runup_slip = runup_slip
        self.pending_s = pending_s
        self.pending_low = pending_low
        self.pending_high = pending_high
        self.past_peak = past_peak
        self.episode_s = episode_s
        self.episode_ratio = episode_ratio
        self.settling = settling
        self.settle_high = settle_high
        self.best_ratio = best_ratio
        self.best_slip = best_slip


_IDLE: Final = WheelTrack()


@dataclass(slots=True)
class FrictionState:
    """The estimate and what it remembers.

    Attributes:
        friction_coefficient: The estimate of the peak mu, the one the limit and cap use.
        friction_std: Its 1-sigma.
        lower_bound: Largest force ratio shown recently.
        source: What the estimate rests on.
        identified: The estimate the last evidence set (the value relaxation starts from).
        identified_peak: The last identified peak itself, before the reserve (0 without one).
        lower_bound_input: The slowly filtered force ratio that feeds the lower bound.
        unexcited_m: Distance travelled with unexcited tires since the last evidence [m].
        wheels: Per-wheel tracks, front_left .. rear_right.
        primed: Whether the filters hold values (from the first evidence on).
    """

    friction_coefficient: Final[float]
    friction_std: Final[float]
    lower_bound: Final[float]
    source: Final[FrictionSource]
    identified: Final[float]
    identified_peak: Final[float]
    lower_bound_input: Final[float]
    unexcited_m: Final[float]
    wheels: Final[tuple[WheelTrack, WheelTrack, WheelTrack, WheelTrack]]
    primed: Final[bool]

    def __init__(self, friction_coefficient: float, friction_std: float, lower_bound: float = 0.0,
                 source: FrictionSource = FrictionSource.PRIOR, identified: float = 0.0,
                 identified_peak: float = 0.0, lower_bound_input: float = 0.0,
                 unexcited_m: float = 0.0,
                 wheels: tuple[WheelTrack, WheelTrack, WheelTrack, WheelTrack] = (
                     _IDLE, _IDLE, _IDLE, _IDLE),
                 primed: bool = False) -> None:
        """Set the fields in order (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.friction_coefficient = friction_coefficient
        self.friction_std = friction_std
        self.lower_bound = lower_bound
        self.source = source
        self.identified = identified
        self.identified_peak = identified_peak
        self.lower_bound_input = lower_bound_input
        self.unexcited_m = unexcited_m
        self.wheels = wheels
        self.primed = primed

    @property
    def past_peak(self) -> bool:
        """Whether any driven wheel is past its peak now."""
        wheels = self.wheels
        return (wheels[0].past_peak or wheels[1].past_peak or wheels[2].past_peak
                or wheels[3].past_peak)


def initial_state(prior: float, settings: FrictionSettings) -> FrictionState:
    """The state before any evidence: the prior, with its standard deviation."""
    return FrictionState(friction_coefficient=prior, friction_std=settings.prior_std)


def _lowpass(previous: float, value: float, alpha: float) -> float:
    return previous + alpha * (value - previous)


PEAK_RISE: Final = 0.002
"""Relative rise of the force ratio above its run-up's largest that counts as still rising."""
PEAK_DROP: Final = 0.02
"""Relative fall of the force ratio below an episode's largest that shows the stable side."""
STABLE_SLIP_FALL: Final = 0.002
"""Fall of the slip below its recent average that, with the ratio falling too, shows the
stable side."""
SETTLE_JUMP: Final = 0.25
"""How much higher than the settle's lowest its highest ratio may be and still count: above
it, the highest straddled the old road."""


NOISE_TIME_S: Final = 0.5
"""Time constant of the noise estimates [s]."""
NOISE_K: Final = 3.0
"""Standard deviations of noise a trend must exceed to count."""
NOISE_TARGET: Final = 0.02
"""Relative noise the identification filter of the force ratio is slowed down to, at most."""
NOISE_FLOOR: Final = 0.005
"""Force-ratio noise the identification filter is never asked to go below."""
MIN_PEAK_RATIO: Final = 0.02
"""Force ratio below which a tire passes too little force to be past its peak (glare ice is
about 0.05): a rolling wheel's noise is no spin."""


SLIP_NOISE_SEED: Final = 1e-8
"""Variance a slip's noise estimate may grow from in one sample, from nothing."""
RATIO_NOISE_SEED: Final = 1e-8
"""Variance a force ratio's noise estimate may grow from in one sample, from nothing."""


def _noise(variance: float, second_difference: float, alpha: float, seed: float) -> float:
    """The noise variance after one more second difference, clipped against outliers."""
    sample = min(second_difference * second_difference / 6.0, 9.0 * variance + seed)
    return _lowpass(variance, sample, alpha)


_Common = tuple[float, float, float, float, tuple[tuple[float, float], tuple[float, float]],
                float, float, int, float, float]
"""A track's filters, noise and run-up for one sample, before its peak decision: the first ten
fields of :class:`WheelTrack`, in order (a tuple: the compiled module keeps it in C values, no
object made for it)."""


def _with_episode(common: _Common, *, pending_s: float = 0.0, pending_low: float = 0.0,
                  pending_high: float = 0.0, past_peak: bool = False, episode_s: float = 0.0,
                  episode_ratio: float = 0.0, settling: bool = False, settle_high: float = 0.0,
                  best_ratio: float = 0.0, best_slip: float = 0.0) -> WheelTrack:
    """``common``'s filters, noise and run-up with this detection and episode."""
    (slip, slip_fast, ratio, ratio_fast, raw, slip_noise, ratio_noise, runup_samples,
     runup_ratio, runup_slip) = common
    return WheelTrack(slip=slip, slip_fast=slip_fast, ratio=ratio, ratio_fast=ratio_fast,
                      raw=raw, slip_noise=slip_noise, ratio_noise=ratio_noise,
                      runup_samples=runup_samples, runup_ratio=runup_ratio,
                      runup_slip=runup_slip, pending_s=pending_s, pending_low=pending_low,
                      pending_high=pending_high, past_peak=past_peak, episode_s=episode_s,
                      episode_ratio=episode_ratio, settling=settling, settle_high=settle_high,
                      best_ratio=best_ratio, best_slip=best_slip)


def _track(track: WheelTrack, evidence: WheelEvidence, settings: FrictionSettings, dt: float,
           alphas: tuple[float, float, float], hold: float, primed: bool) -> WheelTrack:
    """One wheel's filters, its noise and its past-the-peak decision for one sample."""
    raw = (evidence.slip, evidence.force_ratio)
    if not primed:
        return WheelTrack(slip=raw[0], slip_fast=raw[0], ratio=raw[1], ratio_fast=raw[1],
                          raw=(raw, raw))
    identification, fast, noise = alphas
    # Second differences see noise, not trends (var = 6 sigma^2 for white noise); each one is
    # clipped to a few times the current estimate, so that the step of an event (a surface
    # change, a torque step) does not pass for noise, while real noise builds it up in tens of
    # samples.
    (slip_1, ratio_1), (slip_2, ratio_2) = track.raw
    slip_noise = _noise(track.slip_noise, raw[0] - 2.0 * slip_1 + slip_2, noise, SLIP_NOISE_SEED)
    ratio_noise = _noise(track.ratio_noise, raw[1] - 2.0 * ratio_1 + ratio_2, noise,
                         RATIO_NOISE_SEED)
    ratio_fast = _lowpass(track.ratio_fast, raw[1], fast)
    # The identification filter is fast, but not so fast that noise swamps what it shows,
    # and never slower than the trend filter.
    target = max(NOISE_TARGET * abs(ratio_fast), NOISE_FLOOR)
    ratio_alpha = identification if ratio_noise <= 0.0 else max(fast, min(
        identification, 2.0 * target * target / (ratio_noise + target * target)))
    slip = _lowpass(track.slip, raw[0], identification)
    slip_fast = _lowpass(track.slip_fast, raw[0], fast)
    ratio = _lowpass(track.ratio, raw[1], ratio_alpha)
    slip_margin = NOISE_K * math.sqrt(slip_noise)
    ratio_margin = NOISE_K * math.sqrt(ratio_noise * ratio_alpha / (2.0 - ratio_alpha))
    shown = max(ratio, 0.0)
    if slip > track.slip:
        runup_samples = track.runup_samples + 1
        runup_ratio, runup_slip = track.runup_ratio, track.runup_slip
        if runup_samples > 1 and shown > runup_ratio * (1.0 + PEAK_RISE):
            runup_ratio, runup_slip = shown, slip
    else:
        runup_samples, runup_ratio, runup_slip = 0, 0.0, 0.0
    # The filters, noise and run-up of this sample, before any peak decision.
    common = (slip, slip_fast, ratio, ratio_fast, (raw, track.raw[0]), slip_noise, ratio_noise,
              runup_samples, runup_ratio, runup_slip)
    if not track.past_peak:
        # The slip grows while the force ratio does not: dm/ds <= 0, the top of the curve.
        # Either the ratio falls below its own recent average while the slip jumps (a sudden
        # drop of friction), or the slip has grown by a good part since the run-up showed
        # its largest ratio without the ratio rising further; each beyond the noise.
        dropped = ratio < ratio_fast - ratio_margin and (
            slip - slip_fast > settings.slope_slip_rise + slip_margin)
        flat = runup_ratio > 0.0 and ratio <= runup_ratio * (1.0 + PEAK_RISE) and slip > (
            runup_slip * (1.0 + settings.peak_slip_growth) + settings.slope_slip_rise
            + slip_margin)
        above_floor = (slip > settings.min_peak_slip + slip_margin and runup_samples > 0
                       and ratio_fast > MIN_PEAK_RATIO)
        # A sudden drop, or a slip beyond peak_slip, must hold a moment: one sample of a
        # quantised wheel speed can show either. A flat run-up takes samples to build anyway.
        jumped = (above_floor and dropped) or (slip > settings.peak_slip + slip_margin
                                               and ratio_fast > MIN_PEAK_RATIO)
        pending_s = track.pending_s + dt if jumped else 0.0
        pending_low = min(track.pending_low, shown) if track.pending_s > 0.0 else shown
        pending_high = max(track.pending_high, shown) if track.pending_s > 0.0 else shown
        if jumped and pending_s >= settings.detection_hold_s:
            # A sudden drop: the first of the samples that showed it may straddle the old road;
            # the episode settles over them.
            return _with_episode(common, past_peak=True, episode_s=pending_s,
                                 episode_ratio=pending_low, settling=True,
                                 settle_high=pending_high, best_ratio=pending_low,
                                 best_slip=slip)
        if above_floor and flat:
            if shown * (1.0 + SETTLE_JUMP) < runup_ratio:
                # The ratio fell hard during the run-up: a sudden drop seen through noise or
                # a slow filter. Settle as for one, from what is shown now.
                return _with_episode(common, past_peak=True, episode_ratio=shown,
                                     settling=True, settle_high=runup_ratio,
                                     best_ratio=shown, best_slip=slip)
            start = max(runup_ratio, shown)
            return _with_episode(common, past_peak=True, episode_ratio=start,
                                 settle_high=start, best_ratio=start, best_slip=slip)
        return _with_episode(common, pending_s=pending_s, pending_low=pending_low,
                             pending_high=pending_high)
    episode_s = track.episode_s + dt
    # A noisy ratio has a slower identification filter: it takes that much longer to settle.
    lag_s = 3.0 * dt / -math.log1p(-ratio_alpha) if ratio_alpha < 1.0 else 0.0
    settling = track.settling and episode_s <= settings.settle_s + lag_s
    episode_ratio, best_ratio, best_slip = (track.episode_ratio, track.best_ratio,
                                            track.best_slip)
    settle_high = track.settle_high
    if settling:
        # Started on a sudden drop: the first ratios may still straddle the old road, so the
        # estimate takes the lowest until the settle is over.
        episode_ratio = best_ratio = min(episode_ratio, shown)
        settle_high = max(settle_high, shown)
    elif track.settling and settle_high <= (1.0 + SETTLE_JUMP) * episode_ratio:
        # The settle is over: its highest ratio counts unless it stood well above the rest.
        episode_ratio = best_ratio = settle_high
    if not settling and shown > best_ratio:
        best_ratio, best_slip = shown, slip
    if not settling:
        # Hold the largest ratio shown, forgetting it slowly should the road get worse still.
        episode_ratio = shown if shown >= episode_ratio else (
            shown + (episode_ratio - shown) * hold)
    # On the stable side the ratio falls with the slip (dm/ds > 0); past the peak it rises as
    # the slip falls back. Both below their recent averages: the tire is back on the stable side.
    back_on_the_stable_side = (slip < settings.peak_slip
                               and slip_fast - slip > STABLE_SLIP_FALL + slip_margin
                               and ratio < (1.0 - PEAK_RISE) * ratio_fast - ratio_margin)
    if back_on_the_stable_side or slip <= settings.min_peak_slip:
        return _with_episode(common)
    return _with_episode(common, past_peak=True, episode_s=episode_s,
                         episode_ratio=episode_ratio, settling=settling,
                         settle_high=settle_high, best_ratio=best_ratio, best_slip=best_slip)


def update_friction(state: FrictionState, settings: FrictionSettings, *, prior: float,
                    dt: float, evidence: tuple[WheelEvidence | None, ...],
                    utilization: float, distance_m: float = 0.0) -> FrictionState:
    """Take one sample's evidence into the estimate.

    Args:
        state: The state after the previous sample.
        settings: The tuning.
        prior: The configured friction coefficient, ``road.friction_coefficient``.
        dt: Time since the previous sample [s], > 0.
        evidence: Per wheel, front_left .. rear_right: what a driven wheel shows, None for an
            undriven one.
        utilization: Force ratio of the most used driven axle over the current estimate,
            for the relaxation.
        distance_m: Distance the vehicle travelled over ``dt`` [m], for the relaxation hold.
    """
    alphas = (1.0 - math.exp(-dt / settings.identification_time_constant_s),
              1.0 - math.exp(-dt / settings.time_constant_s),
              1.0 - math.exp(-dt / NOISE_TIME_S))
    forget = math.exp(-dt / settings.lower_bound_memory_s)
    hold = math.exp(-dt / settings.peak_memory_s)
    if len(evidence) != len(state.wheels):
        raise ValueError(f'evidence for {len(evidence)} wheels: must be for '
                         f'{len(state.wheels)}, front_left .. rear_right')
    # Index loops rather than zip and generator expressions, which mypyc leaves to the
    # interpreter; the same values in the same order (max and min keep the first extreme).
    tracks: list[WheelTrack] = []
    shown = 0.0
    any_shown = False
    for index in range(len(evidence)):
        wheel = evidence[index]
        if wheel is None:
            tracks.append(_IDLE)
            continue
        tracks.append(_track(state.wheels[index], wheel, settings, dt, alphas, hold,
                             state.primed))
        ratio = max(wheel.force_ratio, 0.0)
        if not any_shown or ratio > shown:
            shown, any_shown = ratio, True
    wheels = (tracks[0], tracks[1], tracks[2], tracks[3])
    spinning: list[WheelTrack] = []
    for track in tracks:  # the list (the compiled 4-tuple would be made an object to iterate)
        if track.past_peak:
            spinning.append(track)
    started = bool(spinning) and not state.past_peak
    if started or not state.primed:
        lower_bound_input = 0.0 if started else shown
    else:
        lower_bound_input = _lowpass(state.lower_bound_input, shown,
                                     1.0 - math.exp(-dt / settings.lower_bound_time_constant_s))
    if spinning:
        # What the tires held before a spin says nothing about the road they spin on: the
        # bound restarts, from what the spinning tires show once settled.
        lowest = spinning[0].episode_ratio
        for track in spinning:
            if track.episode_ratio < lowest:
                lowest = track.episode_ratio
        peak = min(max(lowest, MIN_FRICTION_COEFFICIENT), _MAX_FRICTION_COEFFICIENT)
        estimate = max(peak * (1.0 - settings.peak_reserve), MIN_FRICTION_COEFFICIENT)
        lower_bound = 0.0 if started else state.lower_bound * forget
        settled = [track.ratio for track in spinning if not track.settling]
        if settled:
            lower_bound = max(lower_bound, min(max(settled), peak))
        return FrictionState(
            friction_coefficient=estimate, friction_std=settings.peak_relative_std * peak,
            lower_bound=lower_bound, source=_PEAK, identified=estimate,
            identified_peak=peak, lower_bound_input=lower_bound_input, wheels=wheels,
            primed=True)
    lower_bound = max(state.lower_bound * forget, lower_bound_input)
    estimate, identified, source = state.friction_coefficient, state.identified, state.source
    peak = state.identified_peak
    unexcited = utilization < settings.relax_below_utilization
    unexcited_m = state.unexcited_m + abs(distance_m) if unexcited else 0.0
    if unexcited and unexcited_m >= settings.relaxation_hold_m and estimate != prior:
        estimate = prior + (estimate - prior) * math.exp(-dt / settings.relaxation_time_s)
        if source is not _PRIOR and (
                abs(estimate - prior) <= 0.5 * abs(identified - prior)):
            source, peak = _PRIOR, 0.0
    estimate = min(estimate, max(prior, lower_bound))
    # A tire that passed its peak shows that peak for a moment as it recovers: only a ratio
    # beyond the identified peak and its reserve says the road has got better.
    threshold = peak * (1.0 + settings.peak_reserve) if source is _PEAK else (
        estimate)
    if lower_bound > threshold:
        estimate, source, identified, peak = (lower_bound, _LOWER_BOUND,
                                              lower_bound, 0.0)
    std = (settings.peak_relative_std * peak if source is _PEAK
           else _blended_std(settings, estimate, prior, identified, source))
    estimate = min(max(estimate, MIN_FRICTION_COEFFICIENT), _MAX_FRICTION_COEFFICIENT)
    return FrictionState(friction_coefficient=estimate, friction_std=std,
                         lower_bound=lower_bound, source=source, identified=identified,
                         identified_peak=peak, lower_bound_input=lower_bound_input,
                         unexcited_m=unexcited_m, wheels=wheels, primed=True)


def _blended_std(settings: FrictionSettings, estimate: float, prior: float, identified: float,
                 source: FrictionSource) -> float:
    """The prior's std at the prior, the identified value's at it, linear in between."""
    identified_std = settings.peak_relative_std * max(identified, estimate)
    if source is _LOWER_BOUND:
        return max(identified_std, 0.5 * max(prior - estimate, 0.0))
    span = identified - prior
    if span == 0.0 or (source is _PRIOR and estimate == prior):
        return settings.prior_std if source is _PRIOR else identified_std
    weight = min(max((estimate - prior) / span, 0.0), 1.0)
    return weight * identified_std + (1.0 - weight) * settings.prior_std


def with_prior(state: FrictionState, prior: float, settings: FrictionSettings) -> FrictionState:
    """``state`` after the prior changed: an estimate resting on the prior takes the new one."""
    if state.source is _PRIOR:
        return replace(state, friction_coefficient=prior, friction_std=settings.prior_std)
    return state


register_pickling(globals())
