"""``tract limits``: the book's numbers from a parameter file, as a table and as JSON."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from tract_estimator.cli.main import main
from tract_estimator.core.units import lbf_to_n

CONFIG_DIR = Path(__file__).resolve().parents[2] / 'config'


def test_table_shows_the_book_limit(capsys: pytest.CaptureFixture[str]) -> None:
    """The rear-drive car's open-differential limit is 1201 lb, shown in N and lb."""
    assert main(['limits', '--params', str(CONFIG_DIR / 'gillespie_rwd.yaml')]) == 0
    out = capsys.readouterr().out
    assert '(1201 lb)' in out
    assert 'Limited by         rear_right (wheel friction)' in out
    assert '0.3040 g' in out
    assert out.count('  gear ') == 5


def test_json_has_the_contract_keys(capsys: pytest.CaptureFixture[str]) -> None:
    """--json prints one object with the keys docs/interfaces.md promises."""
    assert main(['limits', '--params', str(CONFIG_DIR / 'gillespie_fwd.yaml'), '--json']) == 0
    document = json.loads(capsys.readouterr().out)
    assert_allclose(document['traction_limit_n'], lbf_to_n(1087.0), rtol=5e-3)
    assert set(document['wheel_loads_n']) == {'front_left', 'front_right', 'rear_left',
                                              'rear_right'}
    assert_allclose(sum(document['wheel_loads_n'].values()), lbf_to_n(3100.0), rtol=1e-5)
    assert len(document['torque_cap_nm']) == 5
    assert document['max_accel_mps2'] > 0


def test_mu_override(capsys: pytest.CaptureFixture[str]) -> None:
    """--mu replaces the file's friction coefficient."""
    main(['limits', '--params', str(CONFIG_DIR / 'gillespie_rwd.yaml'), '--json', '--mu', '0.31'])
    low = json.loads(capsys.readouterr().out)
    assert low['friction_coefficient'] == 0.31
    assert low['traction_limit_lbf'] < 650.0


def test_bad_parameters_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An invalid file or --mu gives exit code 2 and the problems on stderr."""
    assert main(['limits', '--params', str(CONFIG_DIR / 'gillespie_rwd.yaml'), '--mu', '0']) == 2
    assert 'road.friction_coefficient = 0.0: must be in [0.05, 2]' in capsys.readouterr().err
    assert main(['limits', '--params', str(tmp_path / 'none.yaml')]) == 2
    assert 'none.yaml' in capsys.readouterr().err


def test_closed_pipe_is_not_an_error() -> None:
    """Output into a pipe whose reader has gone (`tract limits | head`) exits 0, no traceback."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        result = subprocess.run(
            [sys.executable, '-m', 'tract_estimator.cli.main', 'limits', '--params',
             str(CONFIG_DIR / 'gillespie_rwd.yaml')],
            stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=60, check=False)
    finally:
        os.close(write_end)
    assert 'Traceback' not in result.stderr, result.stderr
    assert result.returncode == 0
