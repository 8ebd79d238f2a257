"""The live player's pieces: input pacing, the step sender, the answer wait, matching.

Time is a :class:`_Clock` that only the fake spin moves, in steps of :data:`TICK_S` (a power of
two, so that sums of them are exact in floating point): every count below is exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pytest

from tract_estimator.player.lockstep import (
    INPUT_SETTLE_S,
    InputPacer,
    LiveSettings,
    StepSender,
    await_answer,
    spin_until,
    unmatched,
)
from tract_estimator.runtime import InputName

TICK_S = 2.0 ** -10
"""About 1 ms, exactly representable."""


@dataclass
class _Clock:
    """Monotonic time [s] that moves only when a spin waits."""

    now_s: float = 0.0

    def __call__(self) -> float:
        return self.now_s


@dataclass
class _Spins:
    """A spin that records how long it was asked to wait and moves the clock that far."""

    clock: _Clock
    calls: list[float] = field(default_factory=list)

    def __call__(self, timeout_s: float) -> None:
        self.calls.append(timeout_s)
        self.clock.now_s += timeout_s


def _never_raised(*_: object) -> Exception:
    raise AssertionError('not expected')


def _running() -> None:
    return None


def test_wheel_speeds_wait_out_the_pause_after_another_input() -> None:
    """before_wheel_speeds returns exactly settle_s after sent_input, spinning meanwhile."""
    clock = _Clock()
    spins = _Spins(clock)
    pacer = InputPacer(spins, settle_s=0.02, clock=clock)
    pacer.sent_input()
    sent = clock()
    pacer.before_wheel_speeds()
    assert clock() - sent == pytest.approx(0.02)
    assert spins.calls == [pytest.approx(0.02)]


def test_no_pause_without_another_input_or_when_turned_off() -> None:
    """Wheel speeds with no torque/gear before them, a second wheel speeds, or 0 s: no spin."""
    clock = _Clock()
    spins = _Spins(clock)
    pacer = InputPacer(spins, settle_s=0.02, clock=clock)
    pacer.before_wheel_speeds()
    assert spins.calls == []
    pacer.sent_input()
    pacer.before_wheel_speeds()
    assert len(spins.calls) == 1
    pacer.before_wheel_speeds()
    assert len(spins.calls) == 1
    off = InputPacer(spins, settle_s=0.0, clock=clock)
    off.sent_input()
    off.before_wheel_speeds()
    assert len(spins.calls) == 1


def test_time_already_spent_counts_towards_the_pause() -> None:
    """When the pause has passed by the time the wheel speeds go out, nothing waits."""
    clock = _Clock()
    spins = _Spins(clock)
    pacer = InputPacer(spins, settle_s=0.001, clock=clock)
    pacer.sent_input()
    clock.now_s += 0.005
    pacer.before_wheel_speeds()
    assert spins.calls == []


def test_a_negative_pause_is_refused() -> None:
    """A settle time below 0 s is a ValueError."""
    with pytest.raises(ValueError, match='must be >= 0'):
        InputPacer(_Spins(_Clock()), settle_s=-0.001)


def test_spin_until_spins_for_the_remaining_time() -> None:
    """spin_until asks for what remains, once, when the spin waits that long."""
    clock = _Clock()
    spins = _Spins(clock)
    spin_until(clock() + 0.01, spins, clock=clock)
    assert spins.calls == [pytest.approx(0.01)]


@dataclass
class _Publisher:
    """Records what is published on one topic, with the time."""

    topic: str
    clock: _Clock
    log: list[tuple[float, str, Any]]

    def publish(self, msg: Any) -> None:
        self.log.append((self.clock(), self.topic, msg))


def _sender(settle_s: float = INPUT_SETTLE_S, headerless: frozenset[InputName] = frozenset(),
            ) -> tuple[StepSender, list[tuple[float, str, Any]]]:
    clock = _Clock()
    log: list[tuple[float, str, Any]] = []
    publishers = {topic: _Publisher(topic, clock, log)
                  for topic in ('/clock', *(name.value for name in InputName))}
    return StepSender(publishers, spin=_Spins(clock), settle_s=settle_s, clock=clock,
                      headerless=headerless), log


def test_each_input_follows_its_clock_and_the_wheel_speeds_follow_the_pause() -> None:
    """/clock at the input's time before each input; wheel speeds the default 1 ms after."""
    sender, log = _sender(LiveSettings().input_settle_s)
    sender.send(InputName.ENGINE_TORQUE, 5_000_000_001, b'torque')
    sender.send(InputName.GEAR, 5_000_000_002, b'gear')
    sender.send(InputName.WHEEL_SPEEDS, 5_000_000_003, b'speeds')
    assert [topic for _, topic, _ in log] == [
        '/clock', 'engine_torque', '/clock', 'gear', '/clock', 'wheel_speeds']
    clocks = [msg.clock for _, topic, msg in log if topic == '/clock']
    assert [(stamp.sec, stamp.nanosec) for stamp in clocks] == [(5, 1), (5, 2), (5, 3)]
    assert [msg for _, topic, msg in log if topic != '/clock'] == [b'torque', b'gear', b'speeds']
    times = {topic: time_s for time_s, topic, _ in log if topic != '/clock'}
    assert times['wheel_speeds'] - times['gear'] == pytest.approx(0.001)


def test_a_headerless_input_follows_its_clock_by_the_pause() -> None:
    """An input the node stamps at receipt goes out settle_s after its /clock; others at once."""
    sender, log = _sender(TICK_S, headerless=frozenset({InputName.ENGINE_TORQUE}))
    sender.send(InputName.ENGINE_TORQUE, 1, b'torque')
    sender.send(InputName.GEAR, 2, b'gear')
    times = [(topic, time_s) for time_s, topic, _ in log]
    assert times == [('/clock', 0.0), ('engine_torque', TICK_S), ('/clock', TICK_S),
                     ('gear', TICK_S)]


def test_a_resend_repeats_the_step_until_it_ends() -> None:
    """A resend publishes the step's inputs again in order; end_step starts a new step."""
    sender, log = _sender(settle_s=0.0)
    sender.send(InputName.ENGINE_TORQUE, 1, b'torque')
    sender.send(InputName.WHEEL_SPEEDS, 1, b'speeds')
    sender.resend()
    assert [msg for _, topic, msg in log if topic != '/clock'] == [
        b'torque', b'speeds', b'torque', b'speeds']
    sender.end_step()
    log.clear()
    sender.send(InputName.WHEEL_SPEEDS, 2, b'next')
    sender.resend()
    assert [msg for _, topic, msg in log if topic != '/clock'] == [b'next', b'next']


def test_await_answer_resends_every_resend_after_s_until_the_answer_comes() -> None:
    """Answer after 50 ticks, resend after 10, spins of 1: resent at ticks 11, 22, 33, 44."""
    clock = _Clock()
    resends: list[float] = []

    def take() -> str | None:
        return 'answer' if clock() >= 50 * TICK_S else None

    result = await_answer(take, exited=_running, spin=_Spins(clock), timeout_s=5.0,
                          resend_after_s=10 * TICK_S, resend=lambda: resends.append(clock()),
                          timed_out=_never_raised, spin_s=TICK_S, clock=clock)
    assert result == 'answer'
    assert resends == [11 * TICK_S, 22 * TICK_S, 33 * TICK_S, 44 * TICK_S]


def test_await_answer_times_out_with_the_number_of_sends() -> None:
    """After timeout_s the error is timed_out(sends), sends counting the first."""
    clock = _Clock()
    resends: list[None] = []
    with pytest.raises(TimeoutError, match=r'^sent 5 times$'):
        await_answer(lambda: None, exited=_running, spin=_Spins(clock), timeout_s=51 * TICK_S,
                     resend_after_s=10 * TICK_S, resend=lambda: resends.append(None),
                     timed_out=lambda sends: TimeoutError(f'sent {sends} times'),
                     spin_s=TICK_S, clock=clock)
    assert len(resends) == 4
    assert clock() == 52 * TICK_S


def test_await_answer_stops_on_the_node_exit_and_on_request() -> None:
    """A node that exited raises exited(); a stop request returns None, before either."""
    clock = _Clock()
    with pytest.raises(ChildProcessError, match='gone'):
        await_answer(lambda: None, exited=lambda: ChildProcessError('gone'),
                     spin=_Spins(clock), timeout_s=5.0, resend_after_s=1.0,
                     resend=lambda: None, timed_out=_never_raised, clock=clock)
    assert await_answer(lambda: None, exited=lambda: ChildProcessError('gone'),
                        spin=_Spins(clock), timeout_s=5.0, resend_after_s=1.0,
                        resend=lambda: None, timed_out=_never_raised,
                        should_stop=lambda: True, clock=clock) is None


@dataclass
class _Endpoint:
    topic_name: str
    count: int

    def get_subscription_count(self) -> int:
        return self.count

    def get_publisher_count(self) -> int:
        return self.count


def test_unmatched_names_publishers_then_subscriptions() -> None:
    """Publishers by key, subscriptions by topic; empty when all have matched."""
    publishers = {'clock': _Endpoint('/clock', 1), 'gear': _Endpoint('gear', 0)}
    subscriptions = [_Endpoint('/ns/torque_cap', 0), _Endpoint('/ns/wheel_loads', 2)]
    assert unmatched(publishers, subscriptions) == ['gear', '/ns/torque_cap']
    assert unmatched({'clock': _Endpoint('/clock', 1)}, []) == []
