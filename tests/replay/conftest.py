"""Fixtures of the replay tests: input bags built in tmp_path, and the tract command."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.messages.cdr import encode_engine_torque, encode_gear_state, encode_wheel_quad
from tract_estimator.messages.topics import INPUT_TOPICS, topic_name

REPO = Path(__file__).resolve().parents[2]

# `tract` with the subcommands this checkout has: cli.limits comes from another branch, and
# the entry point imports every registered module.
TRACT_SNIPPET = (
    'import importlib.util, sys\n'
    'import tract_estimator.cli.main as cli\n'
    'cli.SUBCOMMAND_MODULES = tuple(name for name in cli.SUBCOMMAND_MODULES\n'
    '                               if importlib.util.find_spec(name))\n'
    'sys.exit(cli.main())\n')


def write_input_bag(path: Path, *, seconds: float = 2.0, namespace: str = '',
                    torque_nm: float = 100.0, gear: int = 1, speed_radps: float = 10.0) -> Path:
    """A bag of the three inputs at 100 Hz: constant torque, gear and wheel speeds."""
    with BagWriter(path) as writer:
        ids = {name: writer.add_topic(topic_name(namespace, name), type_name,
                                      qos=OfferedQos.SENSOR_DATA)
               for name, type_name in INPUT_TOPICS.items()}
        start = 1_000_000_000_000
        for index in range(round(seconds * 100)):
            stamp = start + index * 10_000_000
            writer.write(ids['engine_torque'], stamp, encode_engine_torque(stamp, 'b', torque_nm))
            writer.write(ids['gear'], stamp + 1, encode_gear_state(stamp, 'b', gear))
            writer.write(ids['wheel_speeds'], stamp + 2,
                         encode_wheel_quad(stamp, 'b', (speed_radps,) * 4))
    return path


@pytest.fixture
def repo_root() -> Path:
    """The repository root (the scenario parameter paths are relative to it)."""
    return REPO


@pytest.fixture
def input_bag(tmp_path: Path) -> Callable[..., Path]:
    """Build an input bag in tmp_path: ``input_bag(name, seconds=.., namespace=..)``."""
    def build(name: str = 'inputs.mcap', *, seconds: float = 2.0, namespace: str = '',
              torque_nm: float = 100.0, gear: int = 1, speed_radps: float = 10.0) -> Path:
        return write_input_bag(tmp_path / name, seconds=seconds, namespace=namespace,
                               torque_nm=torque_nm, gear=gear, speed_radps=speed_radps)
    return build


@pytest.fixture
def tract_command() -> list[str]:
    """The argv prefix that runs ``tract`` in a subprocess."""
    return [sys.executable, '-c', TRACT_SNIPPET]


@pytest.fixture
def tract_env() -> dict[str, str]:
    """Environment of a ``tract`` subprocess: this checkout first on the Python path."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(REPO), env.get('PYTHONPATH', '')]))
    return env


@pytest.fixture
def tract(tract_command: list[str],
          tract_env: dict[str, str]) -> Callable[..., subprocess.CompletedProcess[str]]:
    """Run ``tract ARGS`` in a subprocess from the repository root."""
    def run(*arguments: str | Path) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*tract_command, *map(str, arguments)], cwd=REPO,
                              capture_output=True, text=True, timeout=120, check=False,
                              env=tract_env)
    return run
