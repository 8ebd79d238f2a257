"""`tract replay` never destroys its input and never leaves half an output behind."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tract_estimator.bag.errors import OutputError
from tract_estimator.bag.mcap_bag import BagReader
from tract_estimator.config.params_file import load_params
from tract_estimator.replay import replay_offline

TractRunner = Callable[..., subprocess.CompletedProcess[str]]
BagFactory = Callable[..., Path]
PARAMS = 'config/gillespie_rwd.yaml'


def _rosbag2_directory(folder: Path, source: Path) -> Path:
    """A rosbag2 directory ``folder`` holding ``source`` as ``<folder>_0.mcap``."""
    folder.mkdir()
    shutil.copyfile(source, folder / f'{folder.name}_0.mcap')
    (folder / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n'
        f'  relative_file_paths:\n    - {folder.name}_0.mcap\n')
    return folder


def _assert_one_line_error(result: subprocess.CompletedProcess[str], *texts: str) -> None:
    assert result.returncode == 2, result.stderr
    assert result.stderr.count('\n') == 1, result.stderr
    assert 'Traceback' not in result.stderr
    for text in texts:
        assert text in result.stderr


def test_out_inside_the_rosbag2_directory_is_refused(tract: TractRunner, repo_root: Path,
                                                     tmp_path: Path) -> None:
    """`--out BAGDIR/BAGDIR_0.mcap` (the input's own file) leaves the input as it was."""
    folder = _rosbag2_directory(tmp_path / 'recording', repo_root / 'bags' / 'rwd_dry_launch.mcap')
    recorded = folder / 'recording_0.mcap'
    before = recorded.read_bytes()
    for out in (recorded, folder / 'replayed.mcap'):
        result = tract('replay', folder, '--params', PARAMS, '--out', out)
        _assert_one_line_error(result, str(out), 'input')
        assert recorded.read_bytes() == before
        assert sorted(entry.name for entry in folder.iterdir()) == ['metadata.yaml',
                                                                     'recording_0.mcap']


def test_out_that_is_a_hard_link_to_the_bag_is_refused(tract: TractRunner, repo_root: Path,
                                                       tmp_path: Path) -> None:
    """A hard link to the input is the input: refused, and the input keeps its bytes."""
    bag = tmp_path / 'bag.mcap'
    shutil.copyfile(repo_root / 'bags' / 'rwd_dry_launch.mcap', bag)
    before = bag.read_bytes()
    (tmp_path / 'link.mcap').hardlink_to(bag)
    result = tract('replay', bag, '--params', PARAMS, '--out', tmp_path / 'link.mcap')
    _assert_one_line_error(result, 'link.mcap', 'is the input')
    assert bag.read_bytes() == before


def test_out_that_is_the_parameter_file_is_refused(tract: TractRunner, repo_root: Path,
                                                   tmp_path: Path) -> None:
    """The parameter file is an input too."""
    params = tmp_path / 'vehicle.yaml'
    shutil.copyfile(repo_root / PARAMS, params)
    before = params.read_bytes()
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params', params,
                   '--out', params)
    _assert_one_line_error(result, 'vehicle.yaml', 'is the input')
    assert params.read_bytes() == before


def test_plot_onto_out_is_refused(tract: TractRunner, repo_root: Path, tmp_path: Path) -> None:
    """Two outputs under one name, or a plot that is no image, are refused before the run."""
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params', PARAMS,
                   '--out', tmp_path / 'out.png', '--plot', tmp_path / 'out.png')
    _assert_one_line_error(result, 'the same file')
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params', PARAMS,
                   '--out', tmp_path / 'out.mcap', '--plot', tmp_path / 'plot.mcap')
    _assert_one_line_error(result, 'plot.mcap', '.png')
    assert list(tmp_path.iterdir()) == []


def test_failed_run_leaves_no_output_and_keeps_old_ones(tract: TractRunner, input_bag: BagFactory,
                                                        tmp_path: Path) -> None:
    """A replay that fails part way writes no OUT, CSV or plot, and keeps the old OUT."""
    bag = input_bag(seconds=60.0)
    data = bytearray(bag.read_bytes())
    data[len(data) // 2:len(data) // 2 + 4000] = b'\xff' * 4000
    bag.write_bytes(bytes(data))
    out = tmp_path / 'results' / 'out.mcap'
    out.parent.mkdir()
    out.write_bytes(b'an earlier replay')
    result = tract('replay', bag, '--params', 'config/default.yaml', '--out', out,
                   '--csv', tmp_path / 'results' / 'csv', '--plot', tmp_path / 'results' / 'p.png')
    _assert_one_line_error(result, str(bag))
    assert out.read_bytes() == b'an earlier replay'
    assert sorted(path.name for path in out.parent.rglob('*')) == ['csv', 'out.mcap']
    assert list((out.parent / 'csv').iterdir()) == []


def test_out_under_a_file_is_one_line(tract: TractRunner, repo_root: Path,
                                      tmp_path: Path) -> None:
    """OUT whose parent is a file: one line naming it, exit 2."""
    (tmp_path / 'plain').write_text('a file')
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params', PARAMS,
                   '--out', tmp_path / 'plain' / 'out.mcap')
    _assert_one_line_error(result, 'plain', 'a file is in the way')


def test_plot_into_a_missing_directory_creates_it(tract: TractRunner, repo_root: Path,
                                                  tmp_path: Path) -> None:
    """--plot into a directory that does not exist yet creates it."""
    plot = tmp_path / 'new' / 'plots' / 'replay.png'
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params', PARAMS,
                   '--out', tmp_path / 'out.mcap', '--plot', plot)
    assert result.returncode == 0, result.stderr
    assert plot.read_bytes()[:4] == b'\x89PNG'
    assert sorted(path.name for path in plot.parent.iterdir()) == ['replay.png']


def test_plot_under_a_file_fails_before_out_is_written(tract: TractRunner, repo_root: Path,
                                                       tmp_path: Path) -> None:
    """A plot that cannot be written is found before the replay: no OUT is written."""
    (tmp_path / 'plain').write_text('a file')
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params', PARAMS,
                   '--out', tmp_path / 'out.mcap', '--plot', tmp_path / 'plain' / 'p.png')
    _assert_one_line_error(result, 'a file is in the way')
    assert sorted(path.name for path in tmp_path.iterdir()) == ['plain']


def test_library_replay_refuses_its_own_input(repo_root: Path, tmp_path: Path) -> None:
    """replay_offline compares identities too (a symbolic link to the bag)."""
    bag = tmp_path / 'bag.mcap'
    shutil.copyfile(repo_root / 'bags' / 'rwd_dry_launch.mcap', bag)
    (tmp_path / 'alias.mcap').symlink_to(bag)
    with pytest.raises(OutputError, match='is the input'):
        replay_offline(bag, load_params(repo_root / PARAMS), tmp_path / 'alias.mcap')
    assert bag.read_bytes() == (repo_root / 'bags' / 'rwd_dry_launch.mcap').read_bytes()


@pytest.fixture
def small_filesystem(tmp_path: Path) -> Iterator[Path]:
    """A 256 KiB tmpfs mounted in tmp_path (needs root and mount; skipped otherwise)."""
    mount_point = tmp_path / 'small'
    mount_point.mkdir()
    if os.geteuid() != 0 or shutil.which('mount') is None:
        pytest.skip('mounting a tmpfs needs root')
    mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs',
                              str(mount_point)], capture_output=True, text=True, check=False)
    if mounted.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {mounted.stderr.strip()}')
    try:
        yield mount_point
    finally:
        subprocess.run(['umount', '--lazy', str(mount_point)], check=False)


def test_disk_full_is_one_line_and_leaves_no_file(tract: TractRunner, repo_root: Path,
                                                  small_filesystem: Path) -> None:
    """ENOSPC on a real full file system: exit 2, one line, no partial file, the old OUT kept."""
    out = small_filesystem / 'out.mcap'
    out.write_bytes(b'an earlier replay')
    result = tract('replay', repo_root / 'bags' / 'rwd_dry_launch.mcap', '--params', PARAMS,
                   '--out', out)
    _assert_one_line_error(result, str(out), 'no space left')
    assert sorted(path.name for path in small_filesystem.iterdir()) == ['out.mcap']
    assert out.read_bytes() == b'an earlier replay'


def test_read_only_file_system_is_refused_at_once(tract: TractRunner, repo_root: Path,
                                                  tmp_path: Path, small_filesystem: Path) -> None:
    """A read-only file system for OUT or the CSV: one line, before the replay writes OUT."""
    remounted = subprocess.run(['mount', '-o', 'remount,ro', str(small_filesystem)],
                               capture_output=True, text=True, check=False)
    if remounted.returncode != 0:
        pytest.skip(f'cannot remount read-only: {remounted.stderr.strip()}')
    bag = repo_root / 'bags' / 'rwd_dry_launch.mcap'
    result = tract('replay', bag, '--params', PARAMS, '--out', small_filesystem / 'out.mcap')
    _assert_one_line_error(result, 'out.mcap', 'read-only file system')
    out = tmp_path / 'out.mcap'
    result = tract('replay', bag, '--params', PARAMS, '--out', out,
                   '--csv', small_filesystem / 'csv')
    _assert_one_line_error(result, 'csv', 'read-only file system')
    assert not out.exists()


def test_sigkilled_replay_leaves_a_file_that_reads_and_repairs(
        tract_command: list[str], tract_env: dict[str, str], tmp_path: Path,
        tract: TractRunner, input_bag: BagFactory, repo_root: Path) -> None:
    """A replay killed outright leaves only its .partial file: replayable, and repairable."""
    long_bag = input_bag('long.mcap', seconds=400.0)
    out = tmp_path / 'out.mcap'
    process = subprocess.Popen([*tract_command, 'replay', str(long_bag), '--params',
                                'config/default.yaml', '--out', str(out)], cwd=repo_root,
                               env=tract_env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60.0
    while not any(partial.stat().st_size > 1_000_000
                  for partial in tmp_path.glob('.out.mcap.*.partial')):
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    assert not out.exists()
    (partial,) = tmp_path.glob('.out.mcap.*.partial')
    with BagReader(partial) as reader:
        assert reader.message_count is None
        assert sum(1 for _ in reader.messages()) > 0
    result = tract('repair', partial)
    assert result.returncode == 0, result.stderr
    assert 'wrote' in result.stdout and 'out.repaired.mcap' in result.stdout
    with BagReader(tmp_path / 'out.repaired.mcap') as reader:
        assert reader.message_count is not None and reader.message_count > 0


def test_repair_of_a_missing_file_is_one_line(tract: TractRunner, tmp_path: Path) -> None:
    """`tract repair` on a missing file: one line, exit 2."""
    result = tract('repair', tmp_path / 'absent.mcap')
    assert result.returncode == 2
    assert result.stderr.count('\n') == 1 and 'absent.mcap' in result.stderr
