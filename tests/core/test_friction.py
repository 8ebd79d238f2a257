"""The friction estimate's rules, one at a time, on hand-made evidence."""

from __future__ import annotations

import dataclasses
import itertools
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tract_estimator.core.friction import (
    FrictionSettings,
    FrictionSource,
    FrictionState,
    WheelEvidence,
    initial_state,
    update_friction,
)

SETTINGS = FrictionSettings()
PRIOR = 0.9
DT = 0.01
RWD = (False, False, True, True)


def _evidence(slip: float, ratio: float, light: tuple[float, float] | None = None,
              ) -> tuple[WheelEvidence | None, ...]:
    """Both rear wheels show ``(slip, ratio)``; ``light`` overrides the right one."""
    right = WheelEvidence(*light) if light else WheelEvidence(slip, ratio)
    return (None, None, WheelEvidence(slip, ratio), right)


def _run(samples: list[tuple[float, float]], *, prior: float = PRIOR,
         settings: FrictionSettings = SETTINGS, utilization: float = 0.9,
         state: FrictionState | None = None) -> list[FrictionState]:
    state = state or initial_state(prior, settings)
    states = []
    for slip, ratio in samples:
        state = update_friction(state, settings, prior=prior, dt=DT,
                                evidence=_evidence(slip, ratio), utilization=utilization)
        states.append(state)
    return states


def _grip(ratio: float, count: int = 50) -> list[tuple[float, float]]:
    """A tire holding ``ratio`` at the small slip of the stable side."""
    return [(0.5 * ratio / 10.0, ratio)] * count


def test_prior_until_there_is_evidence() -> None:
    """Before any sample, and while the tires are barely used, the estimate is the prior."""
    assert initial_state(PRIOR, SETTINGS).friction_coefficient == PRIOR
    state = _run(_grip(0.1), utilization=0.1)[-1]
    assert state.friction_coefficient == PRIOR
    assert state.source is FrictionSource.PRIOR
    assert state.friction_std == SETTINGS.prior_std


def test_gripping_tires_never_lower_the_estimate() -> None:
    """Tires holding well below the prior on the stable side leave the estimate alone."""
    states = _run([(0.002 * step, 0.02 * step) for step in range(1, 30)] + _grip(0.6, 100))
    assert all(state.friction_coefficient == PRIOR for state in states)
    assert not any(state.past_peak for state in states)


def test_a_sudden_drop_is_identified_at_once() -> None:
    """Dry to snow: the ratio falls to 0.3 while the slip runs away; PEAK 0.3 less the reserve."""
    spin = [(0.09, 0.29), (0.15, 0.30), (0.21, 0.287), (0.27, 0.27), (0.33, 0.26)]
    states = _run(_grip(0.65) + spin + [(0.4 + 0.05 * step, 0.25) for step in range(30)])
    first = next(index for index, state in enumerate(states) if state.past_peak)
    assert first == 51  # the second sample on snow: a sudden drop must hold 15 ms
    settled = states[50 + 10]
    assert settled.source is FrictionSource.PEAK
    assert settled.identified_peak == pytest.approx(0.30, abs=0.01)
    assert settled.friction_coefficient == pytest.approx(
        settled.identified_peak * (1.0 - SETTINGS.peak_reserve))
    assert settled.lower_bound <= settled.identified_peak


def test_a_slow_passage_keeps_the_top_of_the_curve() -> None:
    """A torque ramp on ice: the ratio peaks at 0.1 and then only the slip grows."""
    ramp = [(0.01, 0.04), (0.02, 0.07), (0.04, 0.09), (0.07, 0.1), (0.1, 0.0998),
            (0.14, 0.0995), (0.2, 0.099), (0.3, 0.097), (0.45, 0.095), (0.6, 0.094)]
    states = _run(ramp + [(0.7, 0.093)] * 20)
    assert states[-1].past_peak
    assert states[-1].identified_peak == pytest.approx(0.1, abs=0.001)
    detected = next(index for index, state in enumerate(states) if state.past_peak)
    assert ramp[detected][0] <= 0.2  # found well before the slip limit (peak_slip)


def test_back_on_the_stable_side_ends_the_episode_and_keeps_the_value() -> None:
    """When the slip falls below where the ratio peaked, the spin is over; the value stays."""
    up = [(0.01, 0.04), (0.04, 0.09), (0.07, 0.1), (0.1, 0.0998), (0.15, 0.099),
          (0.25, 0.097), (0.4, 0.095)]
    down = [(0.3, 0.097), (0.2, 0.099), (0.1, 0.1), (0.06, 0.098), (0.04, 0.094)]
    states = _run(up + down + _grip(0.094, 20))
    assert states[len(up) - 1].past_peak
    assert not states[-1].past_peak
    assert states[-1].source is FrictionSource.PEAK
    assert states[-1].friction_coefficient == pytest.approx(0.1 * 0.95, abs=0.002)


def test_a_large_slip_is_past_the_peak_whatever_the_force() -> None:
    """Slip beyond peak_slip counts as past the peak even with a rising ratio."""
    states = _run([(0.1 * step, 0.01 * step) for step in range(1, 6)])
    assert states[-1].past_peak == (SETTINGS.peak_slip < 0.5)


def test_the_lower_bound_raises_the_estimate_above_a_low_prior() -> None:
    """Tires that hold 0.7 on a road believed 0.5 show it: LOWER_BOUND, never above shown."""
    states = _run(_grip(0.7, 200), prior=0.5)
    last = states[-1]
    assert last.source is FrictionSource.LOWER_BOUND
    assert 0.69 < last.friction_coefficient <= 0.7
    assert all(state.friction_coefficient <= max(0.5, state.lower_bound) + 1e-12
               for state in states)


def test_a_spike_of_the_observer_does_not_raise_the_bound() -> None:
    """One sample at twice the ratio moves the lower bound by little (its own low-pass)."""
    states = _run([*_grip(0.4, 50), (0.02, 0.8), *_grip(0.4, 5)], prior=0.3)
    assert max(state.lower_bound for state in states) < 0.5


def test_relaxation_returns_to_the_prior_while_unexcited() -> None:
    """After a spin the estimate climbs back to the prior with the relaxation time constant."""
    spin = _run(_grip(0.65) + [(0.09, 0.29), (0.15, 0.3)] + [(0.4, 0.25)] * 10
                + [(0.1, 0.3), (0.05, 0.28), (0.02, 0.2)])
    state = spin[-1]
    identified = state.friction_coefficient
    assert identified < 0.4
    held = _run([(0.0, 0.0)] * 10, utilization=0.0, state=state)
    assert held[-1].friction_coefficient == identified  # not yet: no distance travelled
    steps = round(SETTINGS.relaxation_time_s / DT)
    relaxed = _run([(0.0, 0.0)] * steps, utilization=0.0, state=state,
                   settings=dataclasses.replace(SETTINGS, relaxation_hold_m=0.0))
    expected = PRIOR + (identified - PRIOR) * math.exp(-1.0)
    assert relaxed[-1].friction_coefficient == pytest.approx(expected, rel=0.02)
    assert relaxed[-1].source is FrictionSource.PRIOR
    assert all(later.friction_coefficient >= earlier.friction_coefficient
               for earlier, later in itertools.pairwise(relaxed))


def test_an_excited_tire_holds_the_identified_value() -> None:
    """Held at the cap (utilization near 1) the identified value neither relaxes nor creeps."""
    state = _run(_grip(0.65) + [(0.09, 0.29), (0.15, 0.3)] + [(0.4, 0.25)] * 10
                 + [(0.1, 0.3), (0.05, 0.28), (0.03, 0.285)])[-1]
    held = _run(_grip(0.285, 300), state=state, utilization=1.0)
    assert all(later.friction_coefficient == pytest.approx(state.friction_coefficient)
               for later in held)


@given(samples=st.lists(st.tuples(st.floats(-0.5, 3.0), st.floats(-0.5, 2.5)), min_size=1,
                        max_size=60),
       prior=st.floats(0.05, 2.0), utilization=st.floats(0.0, 2.0))
def test_the_estimate_stays_in_range_and_never_above_prior_and_evidence(
        samples: list[tuple[float, float]], prior: float, utilization: float) -> None:
    """Any evidence: finite, in (0, 2], and never above what the prior and evidence allow."""
    state = initial_state(prior, SETTINGS)
    for slip, ratio in samples:
        state = update_friction(state, SETTINGS, prior=prior, dt=DT,
                                evidence=_evidence(slip, ratio), utilization=utilization)
        assert 0.0 < state.friction_coefficient <= 2.0
        assert math.isfinite(state.friction_std) and state.friction_std >= 0.0
        shown = max(max(ratio, 0.0) for _, ratio in samples)
        assert state.friction_coefficient <= max(prior, shown) + 1e-9
        assert state.lower_bound <= shown + 1e-9
