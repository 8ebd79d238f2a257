"""NodeProcess: the node started as a subprocess, waited for, and stopped."""

from __future__ import annotations

import signal
from collections.abc import Callable
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from tract_estimator_msgs.msg import TractionState

from tests.ros.harness import RWD_CONFIG
from tract_estimator.player.errors import NodeProcessError, NodeRefusedError
from tract_estimator.player.process import NodeProcess


def _spinner(executor: SingleThreadedExecutor) -> Callable[[float], None]:
    return lambda timeout_s: executor.spin_once(timeout_sec=timeout_s)


def test_node_matches_then_exits_zero_on_stop(make_ros_node: Callable[[str], Node],
                                              ros_executor: SingleThreadedExecutor,
                                              ros_env: dict[str, str]) -> None:
    """The node's publisher is discovered under its namespace; leaving the block exits 0."""
    watcher = make_ros_node('watcher')
    subscription = watcher.create_subscription(TractionState, '/np/traction_state',
                                               lambda message: None, 10)
    with NodeProcess(RWD_CONFIG, ros_args=('-r', '__ns:=/np'), env=ros_env) as process:
        process.wait_until(lambda: subscription.get_publisher_count() > 0,
                           spin=_spinner(ros_executor))
        assert process.poll() is None
    assert process.returncode == 0, process.output()
    assert 'Traceback' not in process.output()
    process.close()


def test_invalid_parameters_are_reported_with_the_nodes_words(
        tmp_path: Path, ros_executor: SingleThreadedExecutor, ros_env: dict[str, str]) -> None:
    """A node refusing its parameters raises NodeRefusedError naming code, file and parameter."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text(RWD_CONFIG.read_text(encoding='utf-8').replace(
        'friction_coefficient: 0.62', 'friction_coefficient: 3.0'), encoding='utf-8')
    process = NodeProcess(bad, env=ros_env)
    with process, pytest.raises(NodeProcessError) as caught:
        process.wait_until(lambda: False, spin=_spinner(ros_executor))
    assert isinstance(caught.value, NodeRefusedError)
    message = str(caught.value)
    assert 'exited with code 1 at start-up: its parameters are invalid' in message
    assert str(bad) in message
    assert 'road.friction_coefficient = 3.0' in message
    process.close()


def test_missing_parameter_file_is_exit_code_two(tmp_path: Path,
                                                 ros_executor: SingleThreadedExecutor,
                                                 ros_env: dict[str, str]) -> None:
    """A parameter file rcl cannot read ends the node with code 2, said in the error."""
    process = NodeProcess(tmp_path / 'absent.yaml', env=ros_env)
    with process, pytest.raises(NodeProcessError) as caught:
        process.wait_until(lambda: False, spin=_spinner(ros_executor))
    assert isinstance(caught.value, NodeRefusedError)
    assert 'exited with code 2 at start-up' in str(caught.value)
    assert 'params file' in str(caught.value)
    process.close()


def test_stop_kills_a_node_that_does_not_exit_in_time(make_ros_node: Callable[[str], Node],
                                                      ros_executor: SingleThreadedExecutor,
                                                      ros_env: dict[str, str]) -> None:
    """With no time allowed after SIGINT, stop() kills the running node and reports SIGKILL."""
    watcher = make_ros_node('watcher')
    subscription = watcher.create_subscription(TractionState, '/kill/traction_state',
                                               lambda message: None, 10)
    process = NodeProcess(RWD_CONFIG, ros_args=('-r', '__ns:=/kill'), env=ros_env,
                          stop_timeout_s=0.0)
    process.start()
    # Once spinning, the node takes milliseconds to shut down after SIGINT: too long here.
    process.wait_until(lambda: subscription.get_publisher_count() > 0,
                       spin=_spinner(ros_executor))
    assert process.stop() == -signal.SIGKILL
    assert process.stop() == -signal.SIGKILL
    process.close()
