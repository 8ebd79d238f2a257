"""Live replay through the node process agrees with offline replay, byte for byte.

Every committed bag is replayed both ways in full (about 2 ms per wheel-speed message live, so
~20 s for all seven). The node publishes the CDR bytes offline replay writes, so every output
message received live is the offline one exactly, followed by the zero padding to a multiple
of 4 bytes that Fast DDS puts after a payload (RTPS aligns each submessage to 4 bytes) and that
a raw subscriber, like ``ros2 bag record``, receives with it.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.replay import ReplaySettings, ReplaySummary, replay_offline
from tract_estimator.replay.golden import read_expectation
from tract_estimator.replay.live import LiveReplaySummary, replay_live
from tract_estimator.sim.scenarios import SCENARIOS

REPO = Path(__file__).resolve().parents[2]
NAMES = [scenario.name for scenario in SCENARIOS]
OUTPUT_TOPICS = [output.topic for output in OUTPUTS]


def _params_of(name: str) -> Path:
    return REPO / str(read_expectation(REPO / 'bags' / f'{name}.expected.json')['params'])


def _offline(bag: Path, params: Path, out: Path) -> ReplaySummary:
    return replay_offline(bag, load_params(params), out,
                          settings=ReplaySettings(estimator=load_settings(params)))


def _outputs(path: Path) -> dict[str, list[tuple[int, bytes, Any]]]:
    found: dict[str, list[tuple[int, bytes, Any]]] = {relative: [] for relative in OUTPUT_TOPICS}
    with BagReader(path) as reader:
        for message in reader.messages([f'/{relative}' for relative in OUTPUT_TOPICS]):
            found[message.channel.topic[1:]].append(
                (message.log_time_ns, message.data, reader.decode(message)))
    return found


def _as_delivered(data: bytes) -> bytes:
    """A payload as Fast DDS delivers it: zero-padded to a multiple of 4 bytes."""
    return data + bytes(-len(data) % 4)


def _assert_agree(live_path: Path, offline_path: Path) -> None:
    live, offline = _outputs(live_path), _outputs(offline_path)
    for relative in OUTPUT_TOPICS:
        assert len(live[relative]) == len(offline[relative]) > 0, relative
        for (live_time, live_data, _), (time_ns, data, _) in zip(
                live[relative], offline[relative], strict=True):
            where = f'{relative} at log time {time_ns}: {live_data.hex()} != {data.hex()}'
            assert live_time == time_ns, where
            assert live_data == _as_delivered(data), where


def _live(bag: Path, params: Path, out: Path, env: dict[str, str]) -> LiveReplaySummary:
    result = replay_live(bag, params, out, env=env)
    assert result.node_exit_code == 0, result.node_output
    return result


@pytest.mark.parametrize('name', NAMES)
def test_live_agrees_with_offline(name: str, tmp_path: Path, ros_env: dict[str, str]) -> None:
    """Each bag gives the same outputs, status and summary live as offline; the node exits 0."""
    bag, params = REPO / 'bags' / f'{name}.mcap', _params_of(name)
    offline = _offline(bag, params, tmp_path / 'offline.mcap')
    live = _live(bag, params, tmp_path / 'live.mcap', ros_env)
    assert live.summary.status_counts == offline.status_counts
    assert {**live.summary.as_dict(), 'output': ''} == {**offline.as_dict(), 'output': ''}
    _assert_agree(tmp_path / 'live.mcap', tmp_path / 'offline.mcap')


def test_live_and_offline_read_the_same_estimator_settings(tmp_path: Path,
                                                           ros_env: dict[str, str]) -> None:
    """estimator.* in the file reach both: a 10 ms gear timeout and a 7 N m fallback cap."""
    params = tmp_path / 'rwd.yaml'
    params.write_text((REPO / 'config' / 'gillespie_rwd.yaml').read_text(encoding='utf-8')
                      .rstrip('\n') + '\n    estimator:\n      gear_timeout_s: 0.01\n'
                      '      fallback_torque_cap_nm: 7.0\n', encoding='utf-8')
    bag = REPO / 'bags' / 'rwd_dry_launch.mcap'
    offline = _offline(bag, params, tmp_path / 'offline.mcap')
    live = _live(bag, params, tmp_path / 'live.mcap', ros_env)
    assert live.summary.status_counts == offline.status_counts
    assert offline.status_counts['stale'] == 800
    _assert_agree(tmp_path / 'live.mcap', tmp_path / 'offline.mcap')
    caps = {message.max_torque_nm for _, _, message in _outputs(tmp_path / 'live.mcap')[
        'torque_cap'] if message.header.stamp.nanosec % 100_000_000 > 20_000_000}
    assert caps == {7.0}


def test_diagnostics_are_recorded_on_sim_time(tmp_path: Path, ros_env: dict[str, str]) -> None:
    """With record_diagnostics the node's 1 s report is in the bag, about once per sim second."""
    from tract_estimator.replay.live import LiveSettings

    out = tmp_path / 'live.mcap'
    result = replay_live(REPO / 'bags' / 'rwd_dry_launch.mcap', _params_of('rwd_dry_launch'),
                         out, env=ros_env, settings=LiveSettings(record_diagnostics=True))
    assert 9 <= result.diagnostics <= 11
    with BagReader(out) as reader:
        reports = [reader.decode(message) for message in reader.messages(['/diagnostics'])]
    assert len(reports) == result.diagnostics
    assert reports[-1].status[0].name == '/tract_estimator: traction'


@pytest.fixture
def live_env(tract_env: dict[str, str], ros_env: dict[str, str]) -> dict[str, str]:
    """Environment of a `tract replay --live` subprocess: this checkout, this test's domain."""
    return {**ros_env, 'PYTHONPATH': tract_env['PYTHONPATH']}


def _tract(tract_command: list[str], env: dict[str, str], *arguments: str | Path,
           ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*tract_command, *map(str, arguments)], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120, check=False)


def test_cli_refuses_a_file_the_loaders_refuse(tract_command: list[str],
                                                live_env: dict[str, str],
                                                tmp_path: Path) -> None:
    """A parameter problem found before the node starts: one message, exit 2, no traceback."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text((REPO / 'config' / 'default.yaml').read_text(encoding='utf-8').replace(
        'friction_coefficient: 0.8', 'friction_coefficient: 3.0'), encoding='utf-8')
    result = _tract(tract_command, live_env, 'replay', REPO / 'bags' / 'rwd_dry_launch.mcap',
                    '--params', bad, '--out', tmp_path / 'out.mcap', '--live')
    assert result.returncode == 2
    assert 'road.friction_coefficient' in result.stderr and str(bad) in result.stderr
    assert 'Traceback' not in result.stderr
    assert not (tmp_path / 'out.mcap').exists()


def test_cli_reports_what_the_node_refuses(tract_command: list[str], live_env: dict[str, str],
                                           tmp_path: Path) -> None:
    """A file only the node refuses (an integer diagnostics period): its words, exit 2."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text((REPO / 'config' / 'default.yaml').read_text(encoding='utf-8').rstrip('\n')
                   + '\n    diagnostics:\n      period_s: 1\n', encoding='utf-8')
    result = _tract(tract_command, live_env, 'replay', REPO / 'bags' / 'rwd_dry_launch.mcap',
                    '--params', bad, '--out', tmp_path / 'out.mcap', '--live')
    assert result.returncode == 2
    assert 'exited with code 1 at start-up' in result.stderr
    assert 'diagnostics.period_s = 1' in result.stderr
    assert 'Traceback' not in result.stderr


def test_cli_live_csv_writes_the_diagnostics(tract_command: list[str], live_env: dict[str, str],
                                             tmp_path: Path) -> None:
    """--live --csv: diagnostics.csv beside the topics' files, one row per status, OK here."""
    bag = REPO / 'bags' / 'rwd_dry_launch.mcap'
    result = _tract(tract_command, live_env, 'replay', bag, '--params',
                    REPO / 'config' / 'gillespie_rwd.yaml', '--out', tmp_path / 'out.mcap',
                    '--live', '--csv', tmp_path / 'csv')
    assert result.returncode == 0, result.stderr
    with (tmp_path / 'csv' / 'diagnostics.csv').open(newline='', encoding='utf-8') as stream:
        rows = list(csv.DictReader(stream))
    assert list(rows[0]) == ['log_time_ns', 'stamp_ns', 'time_s', 'name', 'hardware_id',
                             'level', 'level_name', 'message', 'values']
    assert len(rows) >= 5  # the node reports every 1 s of sim time over 10 s
    # STALE only before the first wheel speeds ('no output yet'); OK from then on.
    assert {row['level_name'] for row in rows[1:]} == {'OK'}
    assert rows[0]['level_name'] in ('OK', 'STALE') and rows[0]['level'] in ('0', '3')
    assert 'friction source=PRIOR' in rows[-1]['values'].split('; ')
    # Without --diagnostics the bag holds no /diagnostics (the CSV has them all the same).
    with BagReader(tmp_path / 'out.mcap') as reader:
        assert '/diagnostics' not in {channel.topic for channel in reader.channels}


def _processes_naming(text: str) -> list[int]:
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / 'cmdline').read_bytes()
        except OSError:
            continue
        if text.encode() in command:
            found.append(int(entry.name))
    return found


def test_ctrl_c_leaves_a_valid_bag_and_stops_the_node(tract_command: list[str],
                                                      live_env: dict[str, str],
                                                      tmp_path: Path) -> None:
    """SIGINT mid-replay: exit 130, a readable MCAP of the steps done renamed, no node left."""
    params = tmp_path / 'ctrl_c.yaml'  # a path of this test's own, to find its node by
    params.write_bytes((REPO / 'config' / 'default.yaml').read_bytes())
    out = tmp_path / 'out.mcap'
    process = subprocess.Popen(
        [*tract_command, 'replay', str(REPO / 'bags' / 'shifts_all_gears.mcap'), '--params',
         str(params), '--out', str(out), '--live'], cwd=REPO, env=live_env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    # The bag is written (under a temporary name) once the node is connected.
    while not list(tmp_path.glob('.out.mcap.*.partial')):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.02)
    assert _processes_naming(str(params))
    # Some steps answered, not all: the 2001 steps take ~10 s live, and on a loaded machine the
    # first answer can take over a second after the node matched (0 after 0.5 s was seen with
    # the suite beside a soak run).
    time.sleep(2.0)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert 'interrupted' in stderr
    assert _processes_naming(str(params)) == []
    written = _outputs(out)
    counts = {relative: len(items) for relative, items in written.items()}
    assert 0 < counts['wheel_loads'] < 2001
    assert len(set(counts.values())) == 1, counts
    assert os.path.getsize(out) > 0
    assert not list(tmp_path.glob('.*.partial'))
