"""The live player against the real node process: start-up, one step, teardown."""

from __future__ import annotations

import pytest

from tests.ros.harness import RWD_CONFIG
from tract_estimator.messages.cdr import (
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.player.errors import NodeProcessError, NodeRefusedError
from tract_estimator.player.lockstep import LiveSettings, LockstepPlayer
from tract_estimator.runtime import InputName, Status

STAMP_NS = 1_000_000_000_000


def test_one_step_is_answered_and_the_node_exits_cleanly(ros_env: dict[str, str]) -> None:
    """Torque, gear and wheel speeds in; every output of that stamp out; exit code 0."""
    player = LockstepPlayer(RWD_CONFIG, '/one_step', env=ros_env)
    with player:
        player.send(InputName.ENGINE_TORQUE, STAMP_NS,
                    encode_engine_torque(STAMP_NS, 'base_link', 100.0))
        player.send(InputName.GEAR, STAMP_NS, encode_gear_state(STAMP_NS, 'base_link', 1))
        player.send(InputName.WHEEL_SPEEDS, STAMP_NS,
                    encode_wheel_quad(STAMP_NS, 'base_link', (10.0, 10.0, 10.0, 10.0)))
        answer = player.await_answer(STAMP_NS, what='the only step')
        assert answer is not None
        assert set(answer.data) == {output.topic for output in OUTPUTS}
        record = answer.record(engine_torque_nm=100.0, gear=1)
        assert record.stamp_ns == STAMP_NS
        assert record.status is Status.OK
        assert sum(record.wheel_loads_n) > 0.0
    assert player.node_exit_code == 0, player.node_output
    assert player.resent_steps == 0


def test_a_topic_the_node_does_not_serve_is_named_at_start_up(ros_env: dict[str, str]) -> None:
    """A node whose torque_cap is remapped away never matches: the error names that topic."""
    settings = LiveSettings(startup_timeout_s=3.0, ros_args=('-r', 'torque_cap:=elsewhere'))
    with pytest.raises(NodeProcessError) as caught, LockstepPlayer(
            RWD_CONFIG, '/unmatched', settings=settings, env=ros_env):
        pytest.fail('the player started although a topic cannot match')
    assert not isinstance(caught.value, NodeRefusedError)
    message = str(caught.value)
    # Only torque_cap once the node is up; on a machine too busy to start it in 3 s, all.
    missing = message.partition('did not match ')[2].partition(' within 3 s')[0].split(', ')
    assert '/unmatched/torque_cap' in missing
    assert str(RWD_CONFIG) in message
