"""The node as its own process: help, exit codes, loopback pub/sub, SIGINT, launch file."""

from __future__ import annotations

import ast
import os
import py_compile
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tract_estimator.config.parameter_schema import PHYSICS_PARAMETERS
from tract_estimator.config.params_file import load_params
from tract_estimator.core.estimate import evaluate
from tract_estimator.core.model import VehicleModel

from .harness import REPO_ROOT, RWD_CONFIG, Ros, assert_close, stop_at_random_early_times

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
        # Fixed mu: the probe holds the wheel speeds constant under torque, which the online
        # estimate reads as grip beyond the prior (a lower bound) after a few samples.
        [*_node_command(), '--executor', executor, '--ros-args', '-r', f'__ns:={namespace}',
         '--params-file', str(RWD_CONFIG), '-p', 'estimator.friction.mode:=fixed'],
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
    # No silent default car: the parameter file is a required launch argument.
    [params_file] = [node for node in ast.walk(ast.parse(path.read_text(encoding='utf-8')))
                     if isinstance(node, ast.Call)
                     and getattr(node.func, 'id', '') == 'DeclareLaunchArgument'
                     and isinstance(node.args[0], ast.Constant)
                     and node.args[0].value == 'params_file']
    assert 'default_value' not in {item.arg for item in params_file.keywords}


def _output(result: subprocess.CompletedProcess[str]) -> str:
    return result.stdout + result.stderr


def test_tract_help_lists_node_and_node_help_names_tract_node(ros_domain_id: int) -> None:
    """`tract --help` lists node; `tract node --help` names `tract node` and --ros-args."""
    listing = _run([sys.executable, '-m', 'tract_estimator.cli.main', '--help'], ros_domain_id)
    assert listing.returncode == 0
    assert re.search(r'^\s+node\s+the estimator node itself', listing.stdout, re.MULTILINE)
    node_help = _run([sys.executable, '-m', 'tract_estimator.cli.main', 'node', '--help'],
                     ros_domain_id)
    assert node_help.returncode == 0
    assert node_help.stdout.startswith('usage: tract node [-h] [--executor {single,multi}] '
                                       '[--ros-args ROS_ARGUMENTS ...]')
    assert 'ROS arguments (parameter file, -p name:=value, remaps, namespace) go after' \
        in ' '.join(node_help.stdout.split())


def test_without_parameters_the_node_refuses_to_start(ros_domain_id: int) -> None:
    """No file: exit 1, every required key named, the way to the example car, no traceback."""
    result = _run([*_node_command(), '--ros-args', '-p', 'road.friction_coefficient:=0.5'],
                  ros_domain_id)
    assert result.returncode == 1
    output = _output(result)
    for spec in PHYSICS_PARAMETERS:
        if spec.required and spec.name != 'road.friction_coefficient':
            assert f'{spec.name}: missing ({spec.description})' in output
    assert 'road.friction_coefficient: missing' not in output
    assert 'use_example_vehicle:=true' in output
    assert 'Traceback' not in output


def test_an_empty_gear_list_is_named_not_a_traceback(tmp_path: Path, ros_domain_id: int) -> None:
    """`gear_ratios: []` (no type, no value for rcl) exits 1 with one problem line."""
    text = RWD_CONFIG.read_text(encoding='utf-8').replace(
        'gear_ratios: [3.5, 2.14, 1.36, 1.0, 0.78]', 'gear_ratios: []')
    path = tmp_path / 'empty_gears.yaml'
    path.write_text(text, encoding='utf-8')
    result = _run([*_node_command(), '--ros-args', '--params-file', str(path)], ros_domain_id)
    assert result.returncode == 1
    output = _output(result)
    assert ('drivetrain.gear_ratios = []: must be a non-empty list of floating-point numbers'
            in output)
    assert 'Traceback' not in output and 'Uninitialized' not in output


@pytest.mark.skipif(not Path('/proc/self/status').exists(), reason='needs /proc')
def test_stop_signals_at_random_early_times_exit_cleanly(ros_domain_id: int) -> None:
    """SIGINT and SIGTERM at random times of the start-up: exit 0, at most one line, no trace.

    The times start once the entry point has installed its handler, its very first statement
    (the interpreter's own start before it, ~20 ms, is outside the program's reach).
    """
    commands = [[*command, '--ros-args', '--params-file', str(RWD_CONFIG)] for command in (
        _node_command(), [sys.executable, '-m', 'tract_estimator.ros.node'],
        [sys.executable, '-m', 'tract_estimator.cli.main', 'node'])]
    outcomes = stop_at_random_early_times(commands, _environment(ros_domain_id), trials=15,
                                          seed=12, max_delay_s=0.8,
                                          timeout_s=PROCESS_TIMEOUT_S)
    # The early phase was hit: stopped while importing or starting. (How many random trials
    # reach the spinning node depends on the machine's load; the next test stops a running one.)
    assert any('while starting' in output for *_rest, output in outcomes)


@pytest.mark.parametrize('stop', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_stop_signal_ends_a_running_node_cleanly(ros_domain_id: int,
                                                   stop: signal.Signals) -> None:
    """Once the node has logged its start-up line, SIGINT or SIGTERM: exit 0, no trace."""
    process = subprocess.Popen(
        [*_node_command(), '--ros-args', '--params-file', str(RWD_CONFIG)],
        env=_environment(ros_domain_id), cwd=REPO_ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    assert process.stdout is not None
    lines: list[str] = []
    deadline = time.monotonic() + PROCESS_TIMEOUT_S
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        lines.append(line)
        if 'parameters from' in line:
            break
    assert any('parameters from' in line for line in lines), ''.join(lines)
    process.send_signal(stop)
    try:
        rest, _ = process.communicate(timeout=PROCESS_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        rest, _ = process.communicate()
        pytest.fail(f'{stop.name}: no exit\n{rest}')
    output = ''.join(lines) + rest
    assert process.returncode == 0, output
    assert 'Traceback' not in output and 'KeyboardInterrupt' not in output, output


def test_the_startup_line_and_a_second_node_of_the_same_name(ros_domain_id: int,
                                                              tmp_path: Path) -> None:
    """Each node logs its vehicle and source; the second of one name warns how to rename."""
    command = [*_node_command(), '--ros-args', '--params-file', str(RWD_CONFIG)]
    logs = [tmp_path / 'first.log', tmp_path / 'second.log']
    processes: list[subprocess.Popen[bytes]] = []

    def text(index: int) -> str:
        return logs[index].read_text(encoding='utf-8', errors='replace')

    try:
        for index, log in enumerate(logs):
            with log.open('wb') as sink:
                processes.append(subprocess.Popen(command, env=_environment(ros_domain_id),
                                                  cwd=REPO_ROOT, stdout=sink,
                                                  stderr=subprocess.STDOUT))
            # The second starts once the first runs; each looks during its first seconds.
            deadline = time.monotonic() + PROCESS_TIMEOUT_S
            while 'parameters from' not in text(index) and time.monotonic() < deadline:
                assert processes[index].poll() is None, text(index)
                time.sleep(0.05)
        deadline = time.monotonic() + PROCESS_TIMEOUT_S
        while (not any('another node named' in text(index) for index in range(2))
               and time.monotonic() < deadline):
            time.sleep(0.05)
    finally:
        for process in processes:
            process.send_signal(signal.SIGINT)
        for process in processes:
            process.wait(timeout=PROCESS_TIMEOUT_S)
    outputs = [text(index) for index in range(2)]
    for process, output in zip(processes, outputs, strict=True):
        assert process.returncode == 0, output
        assert (f'/tract_estimator: vehicle 1791.69 kg, rwd (rear solid axle, open '
                f'differential), 5 gears, tire radius 0.3302 m; friction estimated online from '
                f'prior mu 0.62 (estimator.friction.mode online); parameters from '
                f'{RWD_CONFIG}') in output
    warnings = [line for output in outputs for line in output.splitlines()
                if 'another node named /tract_estimator is on the ROS graph' in line]
    assert warnings, outputs
    assert all('-r __node:=NEW_NAME' in line and '-r __ns:=/NAMESPACE' in line
               for line in warnings)
