"""``--live``: the closed loop through DDS, with the real estimator node as a separate process.

At each control instant :class:`LiveLink` hands the live player
(:class:`~tract_estimator.player.lockstep.LockstepPlayer`, shared with ``tract replay --live``)
the instant's ``engine_torque``, ``gear`` (when due) and ``wheel_speeds``, encoded to CDR by
:mod:`tract_estimator.messages.cdr` and all stamped with the instant; the player publishes each
after ``/clock`` at the instant (the node runs with ``use_sim_time``) and waits until the node's
``wheel_loads``, ``traction_state`` and ``torque_cap`` with that stamp have arrived; only then
does the controller act and the car move on. This lock-step makes a live run deterministic:
the node's Estimator sees the same samples in the same order as the in-process one, so its
outputs are bitwise the same (they are compared at every instant, see :class:`ShadowedLink`).

The player's pacing, resends, timeouts and teardown are described in
:mod:`tract_estimator.player.lockstep`; a failure is a
:class:`~tract_estimator.player.errors.LiveRunError` (``LiveLoopError`` is the same class).
Nothing here sets ``ROS_DOMAIN_ID`` or ``ROS_AUTOMATIC_DISCOVERY_RANGE``: both processes take
them from the environment.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

from tract_estimator.messages.cdr import (
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.player.lockstep import LiveSettings, LockstepPlayer
from tract_estimator.prototype.controllers import EstimatorState
from tract_estimator.runtime import InputName, WheelQuad
from tract_estimator.sim.record import FRAME_ID

if TYPE_CHECKING:
    from tract_estimator.prototype.loop import EstimatorLink

DEFAULT_NAMESPACE = '/tract_prototype'
"""Namespace of the node and its topics in a live run, unless the settings name another."""


class LiveLink:
    """An :class:`~tract_estimator.prototype.loop.EstimatorLink` to the node through DDS.

    Build it with :func:`live_link`, which also starts the node.

    Args:
        player: The live player, started and matched with the node.
    """

    def __init__(self, player: LockstepPlayer) -> None:
        """Talk to the node through ``player``."""
        self.player = player
        self._last_gear = 0

    @property
    def resends(self) -> int:
        """How many times an instant's inputs had to be sent again."""
        return self.player.resent_steps

    def exchange(self, stamp_ns: int, torque_nm: float, gear: int | None,
                 wheel_speeds_radps: WheelQuad) -> EstimatorState:
        """Send one instant's inputs (after ``/clock``); the node's outputs with that stamp.

        Raises:
            LiveRunError: No answer within the response timeout, or the node exited.
        """
        player = self.player
        player.send(InputName.ENGINE_TORQUE, stamp_ns,
                    encode_engine_torque(stamp_ns, FRAME_ID, torque_nm))
        if gear is not None:
            player.send(InputName.GEAR, stamp_ns, encode_gear_state(stamp_ns, FRAME_ID, gear))
            self._last_gear = gear
        player.send(InputName.WHEEL_SPEEDS, stamp_ns,
                    encode_wheel_quad(stamp_ns, FRAME_ID, wheel_speeds_radps))
        answer = player.await_answer(stamp_ns, what=f'the wheel_speeds of stamp {stamp_ns} ns')
        assert answer is not None  # no stop request here: Ctrl-C raises KeyboardInterrupt
        return answer.record(engine_torque_nm=torque_nm, gear=self._last_gear)


class ShadowedLink:
    """A link whose answers are compared, instant by instant, with another estimator's.

    The loop obeys ``primary`` (the node); ``shadow`` (the in-process Estimator) is fed the
    same inputs, and every instant whose outputs differ in any bit is counted.

    Attributes:
        compared: Instants compared.
        mismatches: Instants whose outputs differed.
        first_mismatch_ns: Stamp of the first that differed, None if none did.
    """

    def __init__(self, primary: EstimatorLink, shadow: EstimatorLink) -> None:
        """Wrap the two links."""
        self.primary, self.shadow = primary, shadow
        self.compared = 0
        self.mismatches = 0
        self.first_mismatch_ns: int | None = None

    def exchange(self, stamp_ns: int, torque_nm: float, gear: int | None,
                 wheel_speeds_radps: WheelQuad) -> EstimatorState:
        """The primary's answer, after comparing it with the shadow's."""
        answer = self.primary.exchange(stamp_ns, torque_nm, gear, wheel_speeds_radps)
        expected = self.shadow.exchange(stamp_ns, torque_nm, gear, wheel_speeds_radps)
        self.compared += 1
        if answer != expected:
            self.mismatches += 1
            if self.first_mismatch_ns is None:
                self.first_mismatch_ns = stamp_ns
        return answer


@contextmanager
def live_link(params_file: str | os.PathLike[str],
              settings: LiveSettings | None = None) -> Iterator[LiveLink]:
    """Start the node on ``params_file`` and yield a link to it, matched and ready.

    The node, the player and its rclpy context are shut down on leaving the block.

    Args:
        params_file: The node's parameter file.
        settings: The player's settings; the namespace is :data:`DEFAULT_NAMESPACE` unless
            they name one.

    Raises:
        LiveRunError: The node did not start or match in time (NodeRefusedError when it
            refused its parameters).
    """
    settings = settings or LiveSettings()
    if settings.namespace is None:
        settings = dataclasses.replace(settings, namespace=DEFAULT_NAMESPACE)
    assert settings.namespace is not None
    with LockstepPlayer(params_file, settings.namespace, settings=settings,
                        node_name='tract_prototype_sim') as player:
        yield LiveLink(player)
