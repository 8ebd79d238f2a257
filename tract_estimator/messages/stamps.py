"""Stamps as integer nanoseconds, and the range of a ROS Time.

A ``builtin_interfaces/Time`` holds ``int32 sec`` and ``uint32 nanosec`` below 1e9, and ROS
time points (rclpy's and rclcpp's ``Time``) are never negative: a stamp is valid from 0 to
:data:`MAX_STAMP_NS` (2038-01-19 03:14:07.999999999 UTC). The bag tools refuse anything else
with :class:`StampRangeError`, on input, and on output rather than wrap it into another time.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000
MAX_STAMP_NS = (2**31 - 1) * NS_PER_S + NS_PER_S - 1
"""The latest stamp a ROS Time holds [ns]: 2038-01-19 03:14:07.999999999 UTC."""


class StampRangeError(ValueError):
    """A time that is not a valid ROS Time (see the module docstring); the message says why."""


def stamp_from_fields(sec: int, nanosec: int) -> int:
    """The stamp [ns] of a ``builtin_interfaces/Time``; StampRangeError if it is not valid."""
    if not 0 <= nanosec < NS_PER_S:
        raise StampRangeError(f'stamp (sec {sec}, nanosec {nanosec}) is not a ROS Time: '
                              'nanosec must be in [0, 999999999]')
    if sec < 0:
        raise StampRangeError(f'stamp (sec {sec}, nanosec {nanosec}) is not a ROS Time: '
                              'ROS time points are not negative')
    return sec * NS_PER_S + nanosec


def stamp_fields(stamp_ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of a stamp [ns]; StampRangeError outside 0 to MAX_STAMP_NS."""
    if not 0 <= stamp_ns <= MAX_STAMP_NS:
        raise StampRangeError(f'time {stamp_ns} ns is outside what a ROS Time holds (0 to '
                              f'{MAX_STAMP_NS} ns, 2038-01-19 03:14:07 UTC)')
    return divmod(stamp_ns, NS_PER_S)
