"""``tract fleet`` as a command: exit codes, relative manifests, --out-dir, Ctrl-C and resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pyarrow.parquet as pq
import pytest

from bench.synthetic import write_bag
from tests.fleet.bags import REPO, Fleet
from tract_estimator.cli.main import main as tract_main
from tract_estimator.config.params_file import load_params
from tract_estimator.fleet.run import FleetCluster
from tract_estimator.replay import replay_offline

TRACT = [sys.executable, '-m', 'tract_estimator.cli.main']
PARAMS = str(REPO / 'config' / 'gillespie_rwd.yaml')


def tract(*arguments: str | Path, cwd: Path = REPO) -> subprocess.CompletedProcess[str]:
    """Run ``tract ARGS`` to the end."""
    return subprocess.run([*TRACT, *map(str, arguments)], cwd=cwd, capture_output=True,
                          text=True, timeout=300, check=False)


def test_every_bag_read_exits_0(fleet: Fleet, cluster: FleetCluster, tmp_path: Path) -> None:
    """A bag and a folder of bags: exit 0, a summary, the tables, the overview, --out-dir."""
    result = tract('fleet', fleet.root / 'scenarios' / 'rwd_dry_launch.mcap',
                   fleet.root / 'drives', '--params', PARAMS, '--out', tmp_path / 'out',
                   '--out-dir', tmp_path / 'bags', '--scheduler',
                   cluster.address)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('fleet      6 bags in the tables: 6 replayed, 0 not')
    for name in ('bags.parquet', 'bags.csv', 'events.parquet', 'events.csv', 'overview.html'):
        assert (tmp_path / 'out' / name).is_file()
    rows = pq.read_table(tmp_path / 'out' / 'bags.parquet').to_pylist()
    drives = ('drive_3s.mcap', 'drive_4s.mcap', 'drive_5s.mcap', 'drive_6s.mcap', 'long.mcap')
    assert sorted(row['bag'] for row in rows) == sorted([
        str(fleet.root / 'scenarios' / 'rwd_dry_launch.mcap'),
        *(str(fleet.root / 'drives' / name) for name in drives)])
    page = (tmp_path / 'out' / 'overview.html').read_text(encoding='utf-8')
    assert 'tract replay ' in page and 'data:image/png;base64,' in page
    # --out-dir mirrors each bag's path; the file is byte for byte what tract replay writes.
    written = sorted(path for path in (tmp_path / 'bags').rglob('*') if path.is_file())
    assert len(written) == 6 and not [path for path in written if path.name.startswith('.')]
    row = next(row for row in rows if row['bag'].endswith('drive_3s.mcap'))
    assert row['output'] == str(tmp_path / 'bags' / row['bag'].lstrip('/'))
    replay_offline(row['bag'], load_params(PARAMS), tmp_path / 'reference.mcap')
    assert Path(row['output']).read_bytes() == (tmp_path / 'reference.mcap').read_bytes()


def test_relative_manifest_with_bad_bags_exits_2(fleet: Fleet, cluster: FleetCluster,
                                                 tmp_path: Path) -> None:
    """A manifest named relative to the working folder: paths from its folder; exit 2."""
    result = tract('fleet', '--manifest', f'{fleet.root.name}/manifest.csv', '--out',
                   tmp_path / 'out', '--out-dir', tmp_path / 'bags', '--scheduler',
                   cluster.address, cwd=fleet.root.parent)
    assert result.returncode == 2, result.stderr
    table = pq.read_table(tmp_path / 'out' / 'bags.parquet').to_pylist()
    paths = {row['bag']: row['bag_path'] for row in table}
    assert paths['drives/long.mcap'] == f'{fleet.root.name}/drives/long.mcap'
    errors = {row['bag'] for row in table if row['error']}
    assert errors == set(fleet.bad)
    assert sum(line.startswith('error      ') for line in result.stdout.splitlines()) == 5
    assert not [path for path in (tmp_path / 'bags' / 'bad').rglob('*') if path.is_file()]
    assert len(list((tmp_path / 'bags').rglob('*.mcap'))) == len(fleet.good)


@pytest.mark.parametrize(('arguments', 'message'), [
    (('--params', PARAMS), 'name at least one BAG_OR_DIR_OR_GLOB'),
    (('x.mcap', '--params', PARAMS, '--workers', '0'), '--workers 0: must be at least 1'),
    (('x.mcap', '--params', 'nothere.yaml'), 'nothere.yaml'),
    (('x.mcap', '--params', PARAMS, '--slip-threshold', '-1'), 'slip threshold'),
    (('--manifest', 'nothere.csv'), 'nothere.csv: cannot read the manifest'),
    (('x.mcap', '--params', PARAMS, '--remap', 'engine_torque'),
     "--remap 'engine_torque': must be FROM:=TO"),
])
def test_bad_arguments_exit_2(tmp_path: Path, arguments: tuple[str, ...], message: str,
                              capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Arguments, parameter file or manifest refused: one line naming it, exit 2, no tables."""
    monkeypatch.chdir(tmp_path)
    assert tract_main(['fleet', *arguments, '--out', str(tmp_path / 'out')]) == 2
    stderr = capsys.readouterr().err
    assert message in stderr and len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / 'out').exists()


def test_manifest_without_params_column_exits_2(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """A manifest lacking a required column names it."""
    (tmp_path / 'm.csv').write_text('bag,vehicle\na.mcap,car\n', encoding='utf-8')
    assert tract_main(['fleet', '--manifest', str(tmp_path / 'm.csv'), '--out',
                       str(tmp_path / 'out')]) == 2
    assert ('the manifest has no column params (its columns: bag, vehicle)'
            in capsys.readouterr().err)


def _wait_for(condition: object, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if callable(condition) and condition():
            return True
        time.sleep(0.02)
    return False


def test_ctrl_c_leaves_readable_tables_and_resume_completes(cluster: FleetCluster,
                                                            tmp_path: Path) -> None:
    """SIGINT mid-run: exit 130, tables of what finished, no worker left; --resume finishes."""
    folder = tmp_path / 'bags'
    folder.mkdir()
    # Enough work that the run is still going when the first part file (written every 2 s)
    # appears: the compiled replay takes a 120 s bag in ~0.05 s without an output bag, a task
    # ~0.06 s, so 100 of them take ~6 s (hard links: the same bytes under 100 names).
    count = 100
    write_bag(folder / 'bag_00.mcap', duration_s=120.0)
    for index in range(1, count):
        os.link(folder / 'bag_00.mcap', folder / f'bag_{index:02d}.mcap')
    out = tmp_path / 'out'
    process = subprocess.Popen([*TRACT, 'fleet', folder, '--params', PARAMS, '--out', out,
                                '--workers', '1'], cwd=REPO, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(lambda: any((out / 'parts').glob('bags-*.parquet')), 240)
        workers = psutil.Process(process.pid).children(recursive=True)
        assert workers
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert 'interrupted' in stderr and 'Traceback' not in stderr
    # The worker processes and multiprocessing's resource tracker end with the client (the
    # tracker when its pipe closes, a moment after).
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert not [(worker.pid, worker.cmdline()) for worker in alive
                if worker.status() != psutil.STATUS_ZOMBIE]
    table = pq.read_table(out / 'bags.parquet')
    assert 0 < table.num_rows < count
    assert not any(table.column('error').to_pylist())
    assert '(interrupted)' in stdout
    resumed = tract('fleet', folder, '--params', PARAMS, '--out', out, '--resume',
                    '--scheduler', cluster.address)
    assert resumed.returncode == 0, resumed.stderr
    assert f'({table.num_rows} already done)' in resumed.stdout
    complete = pq.read_table(out / 'bags.parquet').to_pylist()
    assert len(complete) == count
    assert len({row['min_margin'] for row in complete}) == 1  # copies of one bag
