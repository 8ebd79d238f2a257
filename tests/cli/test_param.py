"""`tract param list|get|set` against a running node, through its parameter services."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator

import pytest

from tests.ros.harness import REPO_ROOT, RWD_CONFIG, Ros
from tract_estimator.ros.node import TractEstimatorNode


@pytest.fixture
def running_node(monkeypatch: pytest.MonkeyPatch, ros_domain_id: int
                 ) -> Iterator[tuple[TractEstimatorNode, dict[str, str]]]:
    """The node in this process (LOCALHOST discovery), and the environment to reach it."""
    domain = ros_domain_id
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ros = Ros(domain)
    try:
        ros.init(['test', '--ros-args', '--params-file', str(RWD_CONFIG), '-r', '__ns:=/car1'])
        node = TractEstimatorNode(context=ros.context)
        ros.spin(node)
        env = {**os.environ, 'PYTHONPATH': str(REPO_ROOT)}
        yield node, env
    finally:
        ros.close()


def _tract_param(env: dict[str, str], *arguments: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'tract_estimator.cli.main', 'param',
                           *arguments], capture_output=True, text=True, env=env, timeout=60,
                          check=False)


def test_get_set_and_list(running_node: tuple[TractEstimatorNode, dict[str, str]]) -> None:
    """`get` prints the value and type, `set` applies it live, `list` names every parameter."""
    node, env = running_node
    got = _tract_param(env, 'get', '/car1/tract_estimator', 'road.friction_coefficient')
    assert got.returncode == 0, got.stderr
    assert got.stdout == 'road.friction_coefficient = 0.62 (double)\n'
    done = _tract_param(env, 'set', 'car1/tract_estimator', 'road.friction_coefficient', '0.3')
    assert done.returncode == 0, done.stderr
    assert node.estimator.params.road.friction_coefficient == 0.3
    listed = _tract_param(env, 'list', '/car1/tract_estimator')
    assert listed.returncode == 0, listed.stderr
    names = listed.stdout.split()
    assert {'vehicle.mass_kg', 'estimator.max_future_s', 'use_example_vehicle'} <= set(names)
    assert names == sorted(names)


@pytest.mark.parametrize(('name', 'value', 'reason'), [
    ('vehicle.tire_radius_m', '1e-200', 'out of range'),
    ('vehicle.mass_kg', '1500', "expected 'Type.DOUBLE' got 'Type.INTEGER'"),
    ('drivetrain.gear_ratios', '[3.0, 100.0]', 'drivetrain.gear_ratios[1] = 100.0: must be in'),
    ('use_example_vehicle', 'true', 'read-only'),
])
def test_a_refused_value_exits_two_with_the_reason(
        running_node: tuple[TractEstimatorNode, dict[str, str]], name: str, value: str,
        reason: str) -> None:
    """The node's reason is shown, the value is typed as -p types it, nothing changes."""
    node, env = running_node
    refused = _tract_param(env, 'set', '/car1/tract_estimator', name, value)
    assert refused.returncode == 2
    assert refused.stderr.startswith(f'tract param: {name} = ')
    assert reason in refused.stderr
    assert node.estimator.params.vehicle.tire_radius_m == 0.3302


def test_unknown_parameter_and_absent_node(running_node: tuple[TractEstimatorNode, dict[str, str]]
                                           ) -> None:
    """An unknown name exits 2; a node that does not answer exits 1, each with one line."""
    _node, env = running_node
    unknown = _tract_param(env, 'get', '/car1/tract_estimator', 'vehicle.mass')
    assert unknown.returncode == 2
    assert unknown.stderr == ('tract param: vehicle.mass: not a parameter of '
                              '/car1/tract_estimator\n')
    absent = _tract_param(env, 'get', '/nobody', 'x', '--timeout', '0.5')
    assert absent.returncode == 1
    assert absent.stderr.startswith('tract param: no answer from /nobody within 0.5 s')
