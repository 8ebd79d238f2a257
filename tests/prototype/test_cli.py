"""``tract prototype`` from the command line: tables, files, user controllers, errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from tract_estimator.cli.main import main

from .runs import REPO_ROOT


@pytest.fixture(autouse=True)
def _at_repository_root(monkeypatch: pytest.MonkeyPatch) -> None:
    """Run every command from the repository root, as the documentation does."""
    monkeypatch.chdir(REPO_ROOT)


def test_all_prints_one_comparison_table_and_writes_bags_and_plots(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--controller all runs none, cap and cap+slip into one table, with a bag and PNG each."""
    code = main(['prototype', '--scenario', 'rwd_wet', '--controller', 'all', '--duration',
                 '1.0', '--out-dir', str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    header = next(line for line in out.splitlines() if line.startswith('controller'))
    for column in ('time [s]', 'dist [m]', 'peak slip', 'mean slip', 'slip>tgt [s]',
                   'traction use'):
        assert column in header
    rows = [line.split()[0] for line in out.splitlines()[out.splitlines().index(header) + 1:]
            if line.strip() and not line.startswith(('ideal', 'none:', 'cap:', 'cap+slip:'))]
    assert rows == ['none', 'cap', 'cap+slip']
    assert 'ideal (limit held)' in out
    for stem in ('rwd_wet-none', 'rwd_wet-cap', 'rwd_wet-cap-slip'):
        assert (tmp_path / f'{stem}.mcap').stat().st_size > 0
        assert (tmp_path / f'{stem}.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_user_controller_by_dotted_path(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """A module.path:ClassName controller runs beside a built-in and gets its own row and bag."""
    spec = 'examples.slip_limiter:SlipLimiter'
    code = main(['prototype', '--scenario', 'rwd_ice_optimistic', '--controller', 'cap+slip',
                 '--controller', spec, '--duration', '2.0', '--out-dir', str(tmp_path),
                 '--no-plot'])
    out = capsys.readouterr().out
    assert code == 0
    assert any(line.startswith(spec) for line in out.splitlines())
    assert (tmp_path / 'rwd_ice_optimistic-examples.slip_limiter-SlipLimiter.mcap').exists()
    assert not list(tmp_path.glob('*.png'))


@pytest.mark.parametrize(('spec', 'message'), [
    ('examples.missing:Controller', "cannot import 'examples.missing'"),
    ('examples.slip_limiter:Missing', "has no 'Missing'"),
    ('slip_limiter', "unknown controller 'slip_limiter'"),
])
def test_bad_dotted_path_exits_two_with_a_clear_error(
        spec: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A controller that cannot be loaded stops the command with exit 2 and says why."""
    code = main(['prototype', '--scenario', 'rwd_wet', '--controller', spec, '--out-dir',
                 str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 2
    assert message in captured.err
    assert 'Traceback' not in captured.err
    assert not list(tmp_path.iterdir())


def test_list_names_every_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    """--list prints each scenario with its description."""
    assert main(['prototype', '--list']) == 0
    out = capsys.readouterr().out
    for name in ('rwd_dry', 'rwd_wet', 'rwd_ice', 'rwd_ice_optimistic', 'fwd_ice'):
        assert f'{name} ' in out


@pytest.mark.parametrize(('arguments', 'message'), [
    (['--scenario', 'moon'], "no prototype scenario 'moon'"),
    ([], 'name a scenario'),
    (['--scenario', 'rwd_wet', '--params', 'no/such.yaml'], 'cannot read the file'),
    (['--scenario', 'rwd_wet', '--duration', '0'], 'must be > 0 s'),
])
def test_bad_arguments_exit_two(arguments: list[str], message: str,
                                capsys: pytest.CaptureFixture[str]) -> None:
    """Unknown scenario, missing scenario, unreadable file or bad duration: exit 2, explained."""
    assert main(['prototype', *arguments]) == 2
    assert message in capsys.readouterr().err


def test_json_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--json prints the metrics of each run and the ideal as one object."""
    import json

    assert main(['prototype', '--scenario', 'rwd_wet', '--controller', 'cap', '--duration',
                 '0.5', '--out-dir', str(tmp_path), '--no-plot', '--json']) == 0
    document = json.loads(capsys.readouterr().out)
    assert document['scenario'] == 'rwd_wet'
    assert [run['controller'] for run in document['runs']] == ['cap']
    assert document['runs'][0]['time_to_target_s'] is None  # 0.5 s is too short for 60 km/h
    assert document['ideal']['time_to_target_s'] > 7.0
