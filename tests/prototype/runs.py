"""Closed-loop runs shared by the prototype tests, each simulated once per session."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

from tract_estimator.core.friction import FrictionMode
from tract_estimator.prototype import (
    BUILTIN_CONTROLLERS,
    PrototypeScenario,
    load_configuration,
    prototype_scenario,
)
from tract_estimator.prototype.loop import ClosedLoopRun, InProcessLink, run_closed_loop
from tract_estimator.prototype.metrics import LaunchMetrics, driven_slip, launch_metrics
from tract_estimator.prototype.session import PrototypeConfiguration, with_duration

REPO_ROOT = Path(__file__).resolve().parents[2]


def configuration(scenario: PrototypeScenario) -> PrototypeConfiguration:
    """The scenario's own parameter file, read from the repository."""
    return load_configuration(REPO_ROOT / scenario.scenario.params)


@functools.cache
def scenario_run(name: str, controller: str, duration_s: float | None = None,
                 friction: FrictionMode | None = None) -> ClosedLoopRun:
    """A built-in controller's in-process run of a scenario (cut at ``duration_s`` if given).

    ``friction`` overrides the parameter file's ``estimator.friction.mode``.
    """
    scenario = with_duration(prototype_scenario(name), duration_s)
    config = configuration(scenario)
    settings = config.estimator
    if friction is not None:
        settings = dataclasses.replace(
            settings, friction=dataclasses.replace(settings.friction, mode=friction))
    return run_closed_loop(scenario, config.params,
                           BUILTIN_CONTROLLERS[controller](config.controller), label=controller,
                           link=InProcessLink(config.params, settings))


def metrics(name: str, controller: str, duration_s: float | None = None,
            friction: FrictionMode | None = None) -> LaunchMetrics:
    """The launch metrics of :func:`scenario_run`."""
    run = scenario_run(name, controller, duration_s, friction)
    return launch_metrics(run, target_slip=configuration(run.scenario).controller.target_slip)


def slips_after(run: ClosedLoopRun, time_s: float) -> list[float]:
    """The true driven-wheel slip of every instant from ``time_s`` on."""
    return [driven_slip(sample, run.driven_wheels) for sample in run.samples
            if sample.time_s >= time_s]
