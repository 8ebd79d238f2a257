"""``--live``: the closed loop through DDS with the real node in its own process."""

from __future__ import annotations

from pathlib import Path

import pytest

from tract_estimator.prototype import (
    BUILTIN_CONTROLLERS,
    LiveLoopError,
    load_configuration,
    prototype_run,
    prototype_scenario,
)
from tract_estimator.prototype.session import with_duration

from .runs import REPO_ROOT

LIVE_DURATION_S = 3.0
"""Live runs are short: about 1 ms of DDS round trip per 10 ms instant, plus node start-up."""


@pytest.fixture
def local_ros(monkeypatch: pytest.MonkeyPatch, ros_domain_id: int) -> int:
    """This test's own ROS domain, localhost only, for this process and the node it starts."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return ros_domain_id


def test_live_run_is_identical_to_the_in_process_run(local_ros: int, tmp_path: Path) -> None:
    """Lock-step through the node gives bitwise the in-process outputs, metrics and bag."""
    scenario = with_duration(prototype_scenario('rwd_ice_optimistic'), LIVE_DURATION_S)
    configuration = load_configuration(REPO_ROOT / scenario.scenario.params)
    factory = BUILTIN_CONTROLLERS['cap+slip']
    live = prototype_run(scenario, configuration, factory, label='cap+slip', live=True,
                         out_dir=tmp_path / 'live', plot=False)
    offline = prototype_run(scenario, configuration, factory, label='cap+slip',
                            out_dir=tmp_path / 'in_process', plot=False)
    assert live.agreement is not None
    assert live.agreement.compared == len(live.run.samples) == 301
    assert live.agreement.mismatches == 0
    assert live.metrics == offline.metrics
    assert [sample.state for sample in live.run.samples] == [
        sample.state for sample in offline.run.samples]
    assert live.bag is not None and offline.bag is not None
    assert live.bag.read_bytes() == offline.bag.read_bytes()


def test_node_that_cannot_start_gives_a_clear_error(local_ros: int, tmp_path: Path) -> None:
    """A parameter file the node rejects stops the live run with its exit code and reason."""
    text = (REPO_ROOT / 'examples/prototype/rwd_wet.yaml').read_text(encoding='utf-8')
    bad = tmp_path / 'bad_diagnostics.yaml'
    bad.write_text(text.replace('    controller:', '    diagnostics:\n      period_s: -1.0\n'
                                '    controller:'), encoding='utf-8')
    configuration = load_configuration(bad)  # the loop itself ignores diagnostics.*
    with pytest.raises(LiveLoopError) as caught:
        prototype_run(with_duration(prototype_scenario('rwd_wet'), 0.1), configuration,
                      BUILTIN_CONTROLLERS['cap'], label='cap', live=True)
    message = str(caught.value)
    assert 'the tract_estimator node exited with code 1 at start-up' in message
    assert 'diagnostics.period_s' in message
