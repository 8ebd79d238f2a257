"""The node as its own process: help, exit codes, loopback pub/sub, SIGINT, launch file."""

from __future__ import annotations

import ast
import os
import py_compile
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tract_estimator.config.params_file import load_params
from tract_estimator.core.estimate import evaluate
from tract_estimator.core.model import VehicleModel

from .harness import REPO_ROOT, RWD_CONFIG, Ros, assert_close

PROCESS_TIMEOUT_S = 20.0


def _node_command() -> list[str]:
    script = shutil.which('tract_estimator_node')
    return [script] if script else [sys.executable, '-m', 'tract_estimator.ros.node']


def _environment(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get('PYTHONPATH')]))
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _run(command: list[str], domain_id: int) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S,
                          env=_environment(domain_id), cwd=REPO_ROOT, check=False)


@pytest.mark.parametrize('command', [
    pytest.param([sys.executable, '-m', 'tract_estimator.cli.main', 'node', '--help'],
                 id='tract-node'),
    pytest.param([*_node_command(), '--help'], id='console-script')])
def test_help_exits_zero_and_describes_the_node(command: list[str], ros_domain_id: int) -> None:
    """`tract node --help` and the console script print topics and parameters and exit 0."""
    result = _run(command, ros_domain_id)
    assert result.returncode == 0, result.stderr
    for text in ('tract_estimator', 'wheel_speeds', 'torque_cap', 'road.friction_coefficient',
                 'estimator.engine_torque_timeout_s', 'diagnostics.period_s', '--executor'):
        assert text in result.stdout


def test_invalid_parameter_file_exits_nonzero_naming_parameters(tmp_path: Path,
                                                                ros_domain_id: int) -> None:
    """A file with bad values stops the node with exit 1 and names each bad parameter."""
    text = RWD_CONFIG.read_text(encoding='utf-8').replace(
        'friction_coefficient: 0.62', 'friction_coefficient: 3.0').replace(
        'mass_kg: 1791.69', 'mass_kg: 1791\n      mass: 12.0').replace(
        'cg_height_m: 0.5334', 'cg_height_m: -0.5')
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text, encoding='utf-8')
    result = _run([*_node_command(), '--ros-args', '--params-file', str(bad)], ros_domain_id)
    assert result.returncode == 1
    output = result.stdout + result.stderr
    for name in ('road.friction_coefficient', 'vehicle.mass_kg', 'vehicle.cg_height_m',
                 'vehicle.mass: unknown parameter'):
        assert name in output
    assert 'Traceback' not in output


def test_unreadable_parameter_file_exits_two(tmp_path: Path, ros_domain_id: int) -> None:
    """A missing parameter file is an argument error (exit 2) with rcl's reason, no traceback."""
    result = _run([*_node_command(), '--ros-args', '--params-file', str(tmp_path / 'no.yaml')],
                  ros_domain_id)
    assert result.returncode == 2
    assert 'params file' in result.stderr
    assert 'Traceback' not in result.stderr


@pytest.mark.parametrize('executor', ['single', 'multi'])
def test_two_processes_at_the_limit_then_sigint(ros: Ros, monkeypatch: pytest.MonkeyPatch,
                                                executor: str) -> None:
    """Across processes: outputs at the first-gear cap equal the core's; SIGINT exits 0."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = ros.domain_id
    namespace = f'/p{os.getpid()}'
    params = load_params(RWD_CONFIG)
    model = VehicleModel.from_params(params)
    speeds = (5.0 / params.vehicle.tire_radius_m,) * 4
    cap = evaluate(model, engine_torque_nm=0.0, gear=1, wheel_speeds_radps=speeds).torque_cap_nm
    expected = evaluate(model, engine_torque_nm=cap, gear=1, wheel_speeds_radps=speeds)
    assert abs(expected.margin) < 1e-9

    process = subprocess.Popen(
        [*_node_command(), '--executor', executor, '--ros-args', '-r', f'__ns:={namespace}',
         '--params-file', str(RWD_CONFIG)],
        env=_environment(domain), cwd=REPO_ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    try:
        ros.init()
        probe = ros.probe(namespace=namespace)
        ros.spin(probe.node)
        deadline = time.monotonic() + PROCESS_TIMEOUT_S
        outputs = None
        stamp_ns = 5_000_000_000_000
        while outputs is None and time.monotonic() < deadline:
            assert process.poll() is None, process.communicate()[0]
            stamp_ns += 50_000_000
            # Best effort may lose the first samples while discovery completes: send all three.
            probe.publish_inputs(stamp_ns=stamp_ns, torque_nm=cap, gear=1, speeds_radps=speeds)
            time.sleep(0.05)
            found = probe.outputs_for(stamp_ns)
            if found is not None and found[1].status == 0:
                outputs = found
        assert outputs is not None, 'no OK outputs from the node process'
        loads, state, cap_msg = outputs
        for actual, wanted in ((loads.front_left, expected.loads.front_left_n),
                               (loads.front_right, expected.loads.front_right_n),
                               (loads.rear_left, expected.loads.rear_left_n),
                               (loads.rear_right, expected.loads.rear_right_n),
                               (state.drive_force_n, expected.drive_force_n),
                               (state.traction_limit_n, expected.limit.force_n),
                               (state.margin, expected.margin),
                               (state.accel_mps2, expected.accel_mps2),
                               (cap_msg.max_torque_nm, cap)):
            assert_close(actual, wanted)
        assert abs(state.margin) < 1e-6
    finally:
        process.send_signal(signal.SIGINT)
        try:
            output, _ = process.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            process.kill()
            output, _ = process.communicate()
            pytest.fail(f'node did not exit within 5 s of SIGINT:\n{output}')
    assert process.returncode == 0, output
    assert 'Traceback' not in output


def test_launch_file_compiles_and_names_the_executable(tmp_path: Path) -> None:
    """launch/tract_estimator.launch.py compiles and runs tract_estimator_node of the package."""
    path = REPO_ROOT / 'launch' / 'tract_estimator.launch.py'
    py_compile.compile(str(path), doraise=True, cfile=str(tmp_path / 'launch.pyc'))
    calls = [node for node in ast.walk(ast.parse(path.read_text(encoding='utf-8')))
             if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'Node']
    [call] = calls
    keywords = {item.arg: item.value for item in call.keywords}
    for name, value in (('package', 'tract_estimator'), ('executable', 'tract_estimator_node'),
                        ('name', 'tract_estimator')):
        constant = keywords[name]
        assert isinstance(constant, ast.Constant)
        assert constant.value == value
