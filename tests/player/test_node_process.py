"""NodeProcess: the node started as a subprocess, waited for, and stopped."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from tract_estimator_msgs.msg import TractionState

from tests.ros.harness import RWD_CONFIG
from tract_estimator.player.die_with_parent import main as launcher_main
from tract_estimator.player.errors import NodeProcessError, NodeRefusedError
from tract_estimator.player.process import NodeProcess

REPO = Path(__file__).resolve().parents[2]
_PARENT = (
    'import sys, time\n'
    'from tract_estimator.player.process import NodeProcess\n'
    "process = NodeProcess(sys.argv[1], ros_args=('-r', '__ns:=/orphan'))\n"
    'process.start()\n'
    'print(process.pid, flush=True)\n'
    'time.sleep(600)\n')
"""A parent that starts a node and waits: the test kills it with SIGKILL."""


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


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie waiting to be reaped is not)."""
    try:
        status = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return status.rsplit(')', 1)[1].split()[0] != 'Z'


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_node_dies_when_its_parent_is_killed(ros_env: dict[str, str]) -> None:
    """SIGKILL of the process that started the node ends the node too, within seconds."""
    env = {**ros_env, 'PYTHONPATH': str(REPO)}
    parent = subprocess.Popen([sys.executable, '-c', _PARENT, str(RWD_CONFIG)], env=env,
                              stdout=subprocess.PIPE, text=True, cwd=REPO)
    assert parent.stdout is not None
    node = int(parent.stdout.readline())
    try:
        deadline = time.monotonic() + 20.0
        while b'tract_estimator.ros.node' not in Path(f'/proc/{node}/cmdline').read_bytes():
            assert time.monotonic() < deadline, 'the launcher did not exec the node'
            time.sleep(0.05)
        parent.kill()
        parent.wait(timeout=10)
        deadline = time.monotonic() + 5.0
        while _running(node):
            assert time.monotonic() < deadline, 'the node outlived its killed parent'
            time.sleep(0.05)
    finally:
        parent.kill()
        with suppress(ProcessLookupError):
            os.kill(node, signal.SIGKILL)
        parent.stdout.close()


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_launcher_runs_nothing_when_the_parent_is_gone(tmp_path: Path) -> None:
    """A launcher whose parent is not the one named (it died already) exits 1, runs nothing."""
    marker = tmp_path / 'ran'
    result = subprocess.run(
        [sys.executable, '-m', 'tract_estimator.player.die_with_parent', str(os.getpid() + 1),
         '/usr/bin/env', 'touch', str(marker)], env={**os.environ, 'PYTHONPATH': str(REPO)},
        check=False)
    assert result.returncode == 1
    assert not marker.exists()
    result = subprocess.run(
        [sys.executable, '-m', 'tract_estimator.player.die_with_parent', str(os.getpid()),
         '/usr/bin/env', 'touch', str(marker)], env={**os.environ, 'PYTHONPATH': str(REPO)},
        check=False)
    assert result.returncode == 0
    assert marker.exists()


def test_launcher_usage_is_exit_code_two() -> None:
    """Without a parent id and a command the launcher explains itself and exits 2."""
    assert launcher_main(['not-a-pid']) == 2
