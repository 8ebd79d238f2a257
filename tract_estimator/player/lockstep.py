"""Lock-step over DDS: what the two live players share.

``tract replay --live`` (:mod:`tract_estimator.replay.live`) and ``tract prototype --live``
(:mod:`tract_estimator.prototype.live`) both drive the node process
(:class:`~tract_estimator.player.process.NodeProcess`) one step at a time: publish ``/clock``, the
step's ``engine_torque`` and ``gear``, then its ``wheel_speeds``, and wait for the node's three
outputs for that stamp before the next step, sending the step again when a best-effort sample
seems lost. This module holds the pieces of that which are the same in both:

* :func:`unmatched`: which of the player's publishers and subscriptions have not matched yet;
* :class:`InputPacer`: the pause between a step's torque/gear and its wheel speeds (below);
* :func:`await_answer`: the wait for one step's answer, with resends, timeout, the node's exit
  and a stop request;
* :func:`time_msg`: a ``builtin_interfaces/Time`` from nanoseconds.

**Cross-topic order.** DDS orders the samples of one writer, not those of different topics: the
node's middleware can hand it a step's ``wheel_speeds`` before the ``engine_torque`` or ``gear``
published just before them, and the node then answers with the previous torque or gear. On an
idle machine that was not seen; with several test suites on two cores it was, about once in
three full runs of the replay tests. Whether the node's subscription has received a sample
cannot be asked (and ``wait_for_all_acked`` on reliable inputs blocked indefinitely with
rmw_fastrtps 8.4 here), so the players leave :data:`INPUT_SETTLE_S` between a step's last other
input and its wheel speeds. That makes a reordering much less likely, not impossible.

Nothing here imports rclpy at module level: the caller's node, publishers and executor are
passed in, and the prototype imports this only for a live run.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time
    from rclpy.publisher import Publisher
    from rclpy.subscription import Subscription

    from tract_estimator.player.process import NodeProcess

INPUT_SETTLE_S = 0.001
"""Least time between a step's last ``engine_torque``/``gear`` and its ``wheel_speeds`` [s].

DDS does not order samples across topics (see the module's notes), so the other inputs get this
head start on the wheel speeds that the node answers. Time the player spends in between anyway
(writing the bag, decoding) counts towards it. 1 ms is half a lock-step round trip here; 0
turns the pause off.
"""

_NS_PER_S = 1_000_000_000

T = TypeVar('T')


def time_msg(nanoseconds: int) -> Time:
    """``builtin_interfaces/Time`` for a time in nanoseconds."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(nanoseconds, _NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def unmatched(publishers: Mapping[str, Publisher],
              subscriptions: Iterable[Subscription]) -> list[str]:
    """What has not matched yet, as this side sees it; empty once everything has.

    The publishers (by their key) without a subscription, then the subscriptions (by topic)
    without a publisher.
    """
    missing = [name for name, publisher in publishers.items()
               if publisher.get_subscription_count() < 1]
    missing += [subscription.topic_name for subscription in subscriptions
                if subscription.get_publisher_count() < 1]
    return missing


def spin_until(deadline: float, spin: Callable[[float], None]) -> None:
    """Call ``spin(remaining)`` until ``time.monotonic()`` reaches ``deadline``."""
    while (remaining := deadline - time.monotonic()) > 0.0:
        spin(remaining)


class InputPacer:
    """Keeps ``settle_s`` between a step's other inputs and its wheel speeds.

    Call :meth:`sent_input` after publishing an ``engine_torque`` or ``gear`` and
    :meth:`before_wheel_speeds` just before publishing ``wheel_speeds`` (or the ``/clock`` that
    goes with it); the latter spins until ``settle_s`` has passed since the former, if it has
    not already.

    Args:
        spin: Does the caller's ROS work for at most the given time [s].
        settle_s: The pause [s]; 0 for none.
    """

    def __init__(self, spin: Callable[[float], None], settle_s: float = INPUT_SETTLE_S) -> None:
        """Nothing is due before the first input."""
        if not settle_s >= 0.0:
            raise ValueError(f'input settle time {settle_s!r} s: must be >= 0')
        self.spin, self.settle_s = spin, settle_s
        self._due: float | None = None

    def sent_input(self) -> None:
        """An input other than wheel speeds was just published."""
        if self.settle_s > 0.0:
            self._due = time.monotonic() + self.settle_s

    def before_wheel_speeds(self) -> None:
        """Wait out what remains of the pause after the last other input, if anything."""
        if self._due is not None:
            spin_until(self._due, self.spin)
            self._due = None


def await_answer(take: Callable[[], T | None], *, process: NodeProcess,
                 spin: Callable[[float], None], timeout_s: float, resend_after_s: float,
                 resend: Callable[[], None], exited: Callable[[], Exception],
                 timed_out: Callable[[int], Exception],
                 should_stop: Callable[[], bool] | None = None,
                 spin_s: float = 0.01) -> T | None:
    """Spin until ``take()`` gives the answer to the step just sent; None on a stop request.

    Args:
        take: The answer once it is complete, else None.
        process: The node; its exit ends the wait with ``exited()``.
        spin: Does the caller's ROS work for at most the given time [s].
        timeout_s: Longest wait, resends included [s].
        resend_after_s: Wait after which ``resend()`` sends the step again [s], and again
            after as long each time.
        resend: Sends the step again.
        exited: The error to raise when the node has exited.
        timed_out: The error to raise after ``timeout_s``, given how often the step was sent.
        should_stop: Polled while waiting; when it returns True the wait returns None.
        spin_s: Longest single spin [s]: how often the node and ``should_stop`` are checked
            while nothing arrives.

    Raises:
        Exception: ``exited()`` or ``timed_out(sends)``.
    """
    now = time.monotonic()
    give_up, resend_at = now + timeout_s, now + resend_after_s
    sends = 1
    while True:
        answer = take()
        if answer is not None:
            return answer
        if should_stop is not None and should_stop():
            return None
        if process.poll() is not None:
            raise exited()
        now = time.monotonic()
        if now > give_up:
            raise timed_out(sends)
        if now > resend_at:
            resend()
            sends += 1
            resend_at = now + resend_after_s
        spin(spin_s)
