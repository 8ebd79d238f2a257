"""The lock-step pieces both live players share: input pacing, the answer wait, matching."""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass, field

import pytest

from tract_estimator.player.lockstep import (
    INPUT_SETTLE_S,
    InputPacer,
    await_answer,
    spin_until,
    time_msg,
    unmatched,
)
from tract_estimator.player.process import NodeProcess
from tract_estimator.prototype.live import LiveLink, live_link
from tract_estimator.replay.live import LiveSettings


@dataclass
class _Spins:
    """A spin that only records how long it was asked to wait, and waits that long."""

    calls: list[float] = field(default_factory=list)

    def __call__(self, timeout_s: float) -> None:
        self.calls.append(timeout_s)
        time.sleep(min(timeout_s, 0.001))


@dataclass
class _Process:
    """What await_answer asks of the node process."""

    code: int | None = None

    def poll(self) -> int | None:
        return self.code


def _process(code: int | None = None) -> NodeProcess:
    return _Process(code)  # type: ignore[return-value]


def test_the_pause_is_one_millisecond_in_both_players() -> None:
    """The default pause is INPUT_SETTLE_S, 1 ms, for replay --live and prototype --live."""
    assert INPUT_SETTLE_S == 0.001
    assert LiveSettings().input_settle_s == INPUT_SETTLE_S
    for function in (LiveLink, live_link):
        default = inspect.signature(function).parameters['input_settle_s'].default
        assert default == INPUT_SETTLE_S


def test_wheel_speeds_wait_out_the_pause_after_another_input() -> None:
    """before_wheel_speeds returns no sooner than settle_s after sent_input."""
    spins = _Spins()
    pacer = InputPacer(spins, settle_s=0.02)
    pacer.sent_input()
    sent = time.monotonic()
    pacer.before_wheel_speeds()
    assert time.monotonic() - sent >= 0.02
    assert spins.calls and all(0.0 < call <= 0.02 for call in spins.calls)


def test_no_pause_without_another_input_or_when_turned_off() -> None:
    """Wheel speeds with no torque/gear before them, a second wheel speeds, or 0 s: no spin."""
    spins = _Spins()
    pacer = InputPacer(spins, settle_s=0.02)
    pacer.before_wheel_speeds()
    pacer.sent_input()
    pacer.before_wheel_speeds()
    count = len(spins.calls)
    pacer.before_wheel_speeds()
    assert len(spins.calls) == count
    off = InputPacer(spins, settle_s=0.0)
    off.sent_input()
    off.before_wheel_speeds()
    assert len(spins.calls) == count


def test_time_already_spent_counts_towards_the_pause() -> None:
    """When the pause has passed by the time the wheel speeds go out, nothing waits."""
    spins = _Spins()
    pacer = InputPacer(spins, settle_s=0.001)
    pacer.sent_input()
    time.sleep(0.005)
    pacer.before_wheel_speeds()
    assert spins.calls == []


def test_a_negative_pause_is_refused() -> None:
    """A settle time below 0 s is a ValueError."""
    with pytest.raises(ValueError, match='must be >= 0'):
        InputPacer(_Spins(), settle_s=-0.001)


def test_spin_until_spins_for_the_remaining_time() -> None:
    """spin_until asks for at most what remains, until the deadline has passed."""
    spins = _Spins()
    deadline = time.monotonic() + 0.01
    spin_until(deadline, spins)
    assert time.monotonic() >= deadline
    assert all(call <= 0.01 for call in spins.calls)


def _never_raised(*_: object) -> Exception:
    raise AssertionError('not expected')


def test_await_answer_resends_until_the_answer_comes() -> None:
    """The step is sent again every resend_after_s until take() gives the answer."""
    resends: list[float] = []
    answer_at = time.monotonic() + 0.05

    def take() -> str | None:
        return 'answer' if time.monotonic() >= answer_at else None

    result = await_answer(take, process=_process(), spin=_Spins(), timeout_s=5.0,
                          resend_after_s=0.01, resend=lambda: resends.append(time.monotonic()),
                          exited=_never_raised, timed_out=_never_raised, spin_s=0.001)
    assert result == 'answer'
    assert 2 <= len(resends) <= 5


def test_await_answer_times_out_with_the_number_of_sends() -> None:
    """After timeout_s the error is timed_out(sends), sends counting the first."""
    resends: list[None] = []
    with pytest.raises(TimeoutError, match=r'^sent (\d+) times$') as caught:
        await_answer(lambda: None, process=_process(), spin=_Spins(), timeout_s=0.05,
                     resend_after_s=0.01, resend=lambda: resends.append(None),
                     exited=_never_raised,
                     timed_out=lambda sends: TimeoutError(f'sent {sends} times'), spin_s=0.001)
    assert str(caught.value) == f'sent {1 + len(resends)} times'
    assert resends


def test_await_answer_stops_on_the_node_exit_and_on_request() -> None:
    """A node that exited raises exited(); a stop request returns None, before either."""
    with pytest.raises(ChildProcessError, match='gone'):
        await_answer(lambda: None, process=_process(1), spin=_Spins(), timeout_s=5.0,
                     resend_after_s=1.0, resend=lambda: None,
                     exited=lambda: ChildProcessError('gone'), timed_out=_never_raised)
    assert await_answer(lambda: None, process=_process(1), spin=_Spins(), timeout_s=5.0,
                        resend_after_s=1.0, resend=lambda: None, exited=_never_raised,
                        timed_out=_never_raised, should_stop=lambda: True) is None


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
    assert unmatched(publishers, subscriptions) == ['gear', '/ns/torque_cap']  # type: ignore[arg-type]
    assert unmatched({'clock': _Endpoint('/clock', 1)}, []) == []  # type: ignore[dict-item]


def test_time_msg_splits_nanoseconds() -> None:
    """Seconds and nanoseconds of a builtin_interfaces/Time."""
    stamp = time_msg(1_700_000_000_123_456_789)
    assert (stamp.sec, stamp.nanosec) == (1_700_000_000, 123_456_789)
