"""Driving the estimator node from outside: its process, and lock-step playback over DDS.

:mod:`process` starts and stops the node as a child process; :mod:`lockstep` holds what the
live replay and the live prototype loop share to play inputs to it one step at a time.
"""

from __future__ import annotations
