"""The live player: the estimator node driven from outside, over DDS, one step at a time.

:mod:`process` starts and stops the node as a child process; :mod:`lockstep` is the one live
player, :class:`~tract_estimator.player.lockstep.LockstepPlayer`, that ``tract replay --live``
and ``tract prototype --live`` both feed the node through; :mod:`errors` holds the one error
type of a live run. Only :mod:`lockstep` imports rclpy, so this package and its errors load
without it.
"""

from __future__ import annotations
