"""The mypyc build computes what the Python source does, byte for byte, and only runs current.

The comparisons run the compiled modules in this process and the source in a child process
with ``TRACT_ESTIMATOR_PURE_PYTHON=1`` (``tests/compiled_check.py``); they are skipped when
this process does not run the compiled build (``make setup NATIVE=0``, another interpreter).
"""

from __future__ import annotations

import copy
import json
import math
import os
import pickle
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.compiled_check import REPO, replay_all, run_stream
from tract_estimator import compiled
from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.params_file import load_params
from tract_estimator.core.model import VehicleModel
from tract_estimator.messages.layouts import LAYOUTS
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.replay.conversions import fixed_layout, input_from_cdr
from tract_estimator.replay.offline import feed
from tract_estimator.runtime import Estimator, EstimatorOutput, EstimatorSettings, InputName

STATUS = compiled.build_status()
needs_compiled = pytest.mark.skipif(not STATUS.startswith('mypyc'),
                                    reason=f'the compiled build is not in use: {STATUS}')
PARAMS = [REPO / 'config' / 'gillespie_rwd.yaml', REPO / 'config' / 'gillespie_fwd.yaml',
          REPO / 'config' / 'modern_awd.yaml', REPO / 'bags' / 'gillespie_rwd_wet_locked.yaml']


def _pure_python_env() -> dict[str, str]:
    return {**os.environ, compiled.PURE_PYTHON_ENV: '1'}


def test_compiled_modules_are_the_listed_ones_and_load_together() -> None:
    """Either every listed module is an extension module or none is (never a mix)."""
    status = compiled.build_status()
    assert status.startswith(('mypyc', 'pure Python')), status
    assert not status.startswith('mypyc') or (
        status == f'mypyc ({len(compiled.COMPILED_MODULES)} modules)')


def test_pure_python_switch_loads_every_module_from_source() -> None:
    """With the environment variable set, a fresh interpreter imports the ``.py`` files."""
    code = ('import importlib, tract_estimator.compiled as c; '
            'print(all(importlib.import_module(m).__file__.endswith(".py") '
            'for m in c.COMPILED_MODULES)); print(c.build_status())')
    result = subprocess.run([sys.executable, '-c', code], env=_pure_python_env(), cwd=REPO,
                            capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        'True', f'pure Python ({compiled.PURE_PYTHON_ENV}=1)']


def _objects_of_a_run() -> list[object]:
    """Settings, records and states as a wheelspin leaves them: every kind the modules make.

    Not ``ReplaySettings``: its ``InputsConfig`` holds a mapping proxy, which pickles in
    neither build.
    """
    bag = REPO / 'bags' / 'rwd_wet_open.mcap'
    params = load_params(REPO / 'bags' / 'gillespie_rwd_wet.yaml')
    estimator = Estimator(params)
    output: EstimatorOutput | None = None
    with BagReader(bag) as reader:
        layouts = {channel.key: fixed_layout(channel) for channel in reader.channels}
        for message in reader.messages(['/engine_torque', '/gear', '/wheel_speeds']):
            layout = layouts[message.channel.key]
            assert layout is not None
            decoded = input_from_cdr(InputName(message.channel.topic[1:]), layout, message.data,
                                     message.log_time_ns)
            assert decoded is not None
            output = feed(estimator, decoded)
            if output is not None and estimator.friction.past_peak:
                break
    assert output is not None and decoded is not None and estimator.friction.past_peak
    model = VehicleModel.from_params(params)
    return [decoded, decoded.sample, output, output.record, output.estimate,
            output.estimate.limit, estimator.friction, estimator.friction.wheels[2],
            EstimatorSettings(), model, model.gear(1), model.rear,
            *LAYOUTS.values(), *OUTPUTS]


@pytest.mark.parametrize('copier', [pickle.dumps, copy.copy, copy.deepcopy])
def test_records_and_settings_pickle_and_copy(copier: Any) -> None:
    """Pickle (for worker processes), copy and deepcopy give equal objects, in either build."""
    for original in _objects_of_a_run():
        made = copier(original)
        again = pickle.loads(made) if isinstance(made, bytes) else made
        assert type(again) is type(original)
        assert again == original, type(original).__name__


@needs_compiled
def test_a_build_of_other_sources_is_stale() -> None:
    """The manifest matches the sources now; a digest of other source marks its module stale."""
    manifest = compiled.read_manifest()
    assert manifest is not None
    changed = dict(manifest, **{compiled.COMPILED_MODULES[0]: '0' * 64})
    assert compiled.stale_modules(manifest) == []
    assert compiled.stale_modules(changed) == [compiled.COMPILED_MODULES[0]]


@needs_compiled
def test_every_committed_bag_replays_to_the_same_bytes(tmp_path: Path) -> None:
    """Each committed bag, in both friction modes, gives the same output bag and summary."""
    compiled_dir, pure_dir = tmp_path / 'compiled', tmp_path / 'pure'
    compiled_dir.mkdir()
    pure_dir.mkdir()
    names = replay_all(compiled_dir)
    result = subprocess.run(
        [sys.executable, '-m', 'tests.compiled_check', 'replay', str(pure_dir)],
        env=_pure_python_env(), cwd=REPO, capture_output=True, text=True, timeout=600,
        check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[0].startswith('pure Python'), result.stdout
    assert {name.split('-', 1)[0] for name in names} == {'bags', 'independent'}
    for name in names:
        assert (compiled_dir / name).read_bytes() == (pure_dir / name).read_bytes(), name
        summary = Path(name).with_suffix('.json')
        assert (compiled_dir / summary).read_text() == (pure_dir / summary).read_text(), name


@pytest.fixture(scope='module')
def pure_worker() -> Iterator[subprocess.Popen[str]]:
    """A child process that runs input streams through the pure-Python estimator."""
    process = subprocess.Popen([sys.executable, '-m', 'tests.compiled_check', 'worker'],
                               env=_pure_python_env(), cwd=REPO, text=True,
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert process.stdout is not None
    assert process.stdout.readline().startswith('pure Python')
    try:
        yield process
    finally:
        assert process.stdin is not None
        process.stdin.close()
        process.wait(timeout=30)


def _in_pure_python(worker: subprocess.Popen[str], request: dict[str, Any]) -> list[str]:
    assert worker.stdin is not None and worker.stdout is not None
    worker.stdin.write(json.dumps(request) + '\n')
    worker.stdin.flush()
    answer: list[str] = json.loads(worker.stdout.readline())
    return answer


_ODD_FLOATS = st.sampled_from([math.nan, math.inf, -math.inf, 1e6])


@st.composite
def input_streams(draw: st.DrawFn) -> dict[str, Any]:
    """A launch with wheelspin, at jittered stamps, with gaps, reordered, invalid and odd inputs.

    The wheel speeds follow a speed ramp with the driven wheels spinning up and down (so the
    observer and the friction estimate see peaks), plus noise; faults are drawn per tick.
    """
    ticks = draw(st.integers(5, 120))
    period_ns = draw(st.sampled_from([1_000_000, 10_000_000, 20_000_000]))
    speed = draw(st.floats(0.0, 40.0))
    accel = draw(st.floats(-5.0, 40.0))
    spin_rate = draw(st.floats(-2.0, 8.0))
    noise = draw(st.floats(0.0, 0.5))
    torque = draw(st.floats(-150.0, 400.0))
    gear = draw(st.sampled_from([1, 1, 2, 3, 0, -1]))
    driven = draw(st.sampled_from([(False, False, True, True), (True, True, False, False),
                                   (True, True, True, True)]))
    stamp = draw(st.integers(10**10, 10**12))  # stepping back stays a valid ROS Time
    inputs: list[list[Any]] = [['torque', stamp, torque], ['gear', stamp, gear]]
    for tick in range(ticks):
        fault = draw(st.sampled_from(['none'] * 12 + [
            'gap', 'back', 'same', 'torque', 'bad_torque', 'gear', 'bad_wheels', 'spin']))
        step = {'gap': draw(st.integers(300_000_000, 2_000_000_000)),
                'back': -draw(st.integers(1, 3 * period_ns)), 'same': 0}.get(
            fault, period_ns + draw(st.integers(-period_ns // 10, period_ns // 10)))
        stamp += step
        if fault == 'torque':
            torque = draw(st.floats(-300.0, 600.0))
            inputs.append(['torque', stamp, torque])
        elif fault == 'bad_torque':
            inputs.append(['torque', stamp, draw(_ODD_FLOATS)])
        elif fault == 'gear':
            inputs.append(['gear', stamp, draw(st.integers(-2, 7))])
        elif tick % 10 == 0:
            inputs.append(['torque', stamp, torque])
        rolling = (speed + accel * tick * period_ns * 1e-9) / 0.3
        spin = spin_rate * tick + (draw(st.floats(5.0, 60.0)) if fault == 'spin' else 0.0)
        speeds = [rolling + (spin if flag else 0.0) + draw(st.floats(-noise, noise))
                  for flag in driven]
        if fault == 'bad_wheels':
            speeds[draw(st.integers(0, 3))] = draw(_ODD_FLOATS)
        inputs.append(['wheels', stamp, speeds])
    return {'params': str(draw(st.sampled_from(PARAMS))),
            'mode': draw(st.sampled_from(['online', 'fixed'])), 'inputs': inputs}


@needs_compiled
@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(request=input_streams())
def test_input_streams_give_the_same_outputs(pure_worker: subprocess.Popen[str],
                                             request: dict[str, Any]) -> None:
    """Random streams (gaps, stale, invalid and reordered inputs, gear changes) agree exactly."""
    assert run_stream(request) == _in_pure_python(pure_worker, request)
