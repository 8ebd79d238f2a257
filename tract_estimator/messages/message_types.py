"""What this package reads of a decoded message, as Protocols: stamps and headers.

A message reaches the code decoded by rclpy (the classes of ``tract_estimator_msgs``, typed by
the stubs in ``typings/``), by ``mcap_ros2`` or by rosbags, each with its own classes; what the
code relies on is only that a header has a stamp of ``sec`` and ``nanosec``. These Protocols
say so, so that any of them type-checks and nothing is ``Any``. The fields after the header
are read by name from the layouts (:func:`~tract_estimator.messages.layouts.message_values`).
"""

from __future__ import annotations

from typing import Protocol

__all__ = ['HeaderLike', 'StampedMessage', 'TimeLike']


class TimeLike(Protocol):
    """A ``builtin_interfaces/Time``: whole seconds and nanoseconds."""

    @property
    def sec(self) -> int:
        """Seconds [s]."""
        ...

    @property
    def nanosec(self) -> int:
        """Nanoseconds within the second [ns]."""
        ...


class HeaderLike(Protocol):
    """A ``std_msgs/Header``."""

    @property
    def stamp(self) -> TimeLike:
        """When the data was taken."""
        ...

    @property
    def frame_id(self) -> str:
        """The frame the data refers to."""
        ...


class StampedMessage(Protocol):
    """Any message that starts with a ``std_msgs/Header``, as every one of ours does."""

    @property
    def header(self) -> HeaderLike:
        """The message's header."""
        ...
