"""The replay plot: slip, gear, friction, truth said only with truth, limits told apart."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import matplotlib
import pytest

from bench.synthetic import write_bag
from tract_estimator.config.params_file import load_params
from tract_estimator.replay import ReplayLog, replay_offline
from tract_estimator.replay.plot import draw_replay, plot_replay

matplotlib.use('Agg')
import matplotlib.pyplot as plt
from matplotlib.figure import Figure


def _log(bag: Path, params: Path, out: Path) -> ReplayLog:
    log = ReplayLog()
    replay_offline(bag, load_params(params), out, log=log)
    return log


@pytest.fixture
def figures() -> Iterator[list[Figure]]:
    """Figures drawn by a test, closed after it."""
    drawn: list[Figure] = []
    yield drawn
    for figure in drawn:
        plt.close(figure)


def _labels(figure: Figure) -> list[str]:
    return [axis.get_ylabel() for axis in figure.axes]


def _legend(figure: Figure, index: int) -> list[str]:
    legend = figure.axes[index].get_legend()
    return [text.get_text() for text in legend.get_texts()] if legend else []


def test_truth_and_coinciding_limits(repo_root: Path, tmp_path: Path,
                                     figures: list[Figure]) -> None:
    """A bag with truth whose estimated limit is the true one: both said, both drawn."""
    log = _log(repo_root / 'bags' / 'rwd_dry_launch.mcap', repo_root / 'config' /
               'gillespie_rwd.yaml', tmp_path / 'out.mcap')
    figure = draw_replay(log, title='bags/rwd_dry_launch.mcap',
                         params_file='config/gillespie_rwd.yaml', slip_threshold=0.15)
    figures.append(figure)
    labels = _labels(figure)
    assert 'wheel load [N]\n(dashed: truth)' in labels
    assert 'gear' in labels and 'friction coefficient [-]' in labels
    assert 'limit at true mu (coincides with the traction limit)' in _legend(figure, 1)
    force = figure.axes[1]
    styles = {line.get_label(): (line.get_linestyle(), line.get_linewidth())
              for line in force.get_lines()}
    assert styles['traction limit'] != styles[
        'limit at true mu (coincides with the traction limit)']
    assert 'threshold 0.15' in _legend(figure, 3)
    assert {'estimate +- 1 sigma', 'friction estimate', 'true mu'} <= set(_legend(figure, 4))
    assert figure.get_suptitle() == ('bags/rwd_dry_launch.mcap\n'
                                     'parameters config/gillespie_rwd.yaml; offline, in process')


def test_no_truth_no_truth_labels(repo_root: Path, tmp_path: Path,
                                  figures: list[Figure]) -> None:
    """A bag without truth: no 'dashed: truth', no truth curves; a live replay says so."""
    write_bag(tmp_path / 'drive.mcap', duration_s=3.0)
    log = _log(tmp_path / 'drive.mcap', repo_root / 'config' / 'gillespie_rwd.yaml',
               tmp_path / 'out.mcap')
    figure = draw_replay(log, params_file='p.yaml', live=True)
    figures.append(figure)
    assert not [label for label in _labels(figure) if 'truth' in label]
    assert not [text for index in range(len(figure.axes)) for text in _legend(figure, index)
                if 'true' in text or 'truth' in text]
    assert figure.get_suptitle() == 'parameters p.yaml; live: through the node process over DDS'


def test_limits_that_differ_are_not_said_to_coincide(repo_root: Path, tmp_path: Path) -> None:
    """Wheelspin on a wet road: the limit at the true mu is its own curve; the PNG is written."""
    log = _log(repo_root / 'bags' / 'rwd_wet_open.mcap', repo_root / 'bags' /
               'gillespie_rwd_wet.yaml', tmp_path / 'out.mcap')
    figure = draw_replay(log)
    try:
        assert 'limit at true mu' in _legend(figure, 1)
    finally:
        plt.close(figure)
    path = plot_replay(log, tmp_path / 'plot.png')
    assert path.read_bytes()[:4] == b'\x89PNG'
