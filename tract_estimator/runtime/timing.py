"""The estimator's "now": the newest wheel-speed stamp; samples from the future; clock jumps.

Ages are judged at the stamp of the wheel-speed sample being evaluated, so a sample stamped
after it has a negative age and never times out. Two rules keep that from hiding a dead input:

* a torque or gear sample stamped more than ``max_future_s`` ahead of the newest wheel-speed
  stamp is rejected (:meth:`StampClock.future_problem`);
* wheel-speed stamps that step back by more than ``max_future_s`` (a bag played with ``--loop``,
  a ``/clock`` reset) are a clock jump: the estimator drops every accepted sample stamped further
  ahead of the new time, so that ages restart from it (:meth:`StampClock.advance`). The first
  wheel speeds are treated the same way, for samples that arrived before them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from tract_estimator.compiled import register_pickling

_NS_PER_S: Final = 1e9


def tolerance_ns(max_future_s: float) -> int:
    """``max_future_s`` [s] in integer nanoseconds."""
    return round(max_future_s * _NS_PER_S)


@dataclass(slots=True)
class StampClock:
    """The newest wheel-speed stamp and the clock jumps seen.

    Attributes:
        newest_ns: The newest wheel-speed stamp [ns], None before the first.
        jumps: How often the wheel-speed stamps went back by more than the tolerance.
        last_jump: The latest jump, e.g. ``wheel_speeds stamps went back 10.000 s``.
    """

    newest_ns: int | None = None
    jumps: int = 0
    last_jump: str = ''

    def future_problem(self, stamp_ns: int, max_future_s: float, *,
                       limit_ns: int | None = None) -> str | None:
        """Why a torque or gear stamped ``stamp_ns`` is too far ahead, or None if it is not.

        ``limit_ns``: ``tolerance_ns(max_future_s)`` when the caller has it already.
        """
        newest_ns = self.newest_ns
        if newest_ns is None:
            return None
        if limit_ns is None:
            limit_ns = tolerance_ns(max_future_s)
        if stamp_ns - newest_ns <= limit_ns:
            return None
        return (f'stamp {(stamp_ns - newest_ns) / _NS_PER_S:.3f} s ahead of the newest wheel '
                f'speeds: more than estimator.max_future_s = {max_future_s:g} s')

    def advance(self, stamp_ns: int, max_future_s: float, *,
                limit_ns: int | None = None) -> str | None:
        """Take a wheel-speed stamp as "now".

        Returns None normally. At the first stamp, and when the stamps went back by more than
        ``max_future_s``, returns why samples stamped further ahead than that must be dropped.
        ``limit_ns``: ``tolerance_ns(max_future_s)`` when the caller has it already.
        """
        newest_ns = self.newest_ns
        self.newest_ns = stamp_ns
        if newest_ns is None:
            return f'more than estimator.max_future_s = {max_future_s:g} s'
        if limit_ns is None:
            limit_ns = tolerance_ns(max_future_s)
        if stamp_ns >= newest_ns - limit_ns:
            self.newest_ns = max(newest_ns, stamp_ns)
            return None
        self.jumps += 1
        back_s = (newest_ns - stamp_ns) / _NS_PER_S
        self.last_jump = f'wheel_speeds stamps went back {back_s:.3f} s'
        return f'the {self.last_jump}'


register_pickling(globals())
