"""One ``tract prototype`` run end to end: configuration, loop, metrics, bag and plot."""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from tract_estimator.config.estimator_settings import settings_from_flat
from tract_estimator.config.params_file import params_from_flat, read_parameter_file
from tract_estimator.prototype.controllers import ControllerFactory, ControllerSettings
from tract_estimator.prototype.loop import (
    ClosedLoopRun,
    InProcessLink,
    run_closed_loop,
)
from tract_estimator.prototype.metrics import LaunchMetrics, launch_metrics
from tract_estimator.prototype.record import write_run_bag

if TYPE_CHECKING:
    from collections.abc import Callable

    from tract_estimator.core.params import TractionParams
    from tract_estimator.prototype.scenarios import PrototypeScenario
    from tract_estimator.runtime import EstimatorSettings


@dataclass(frozen=True, slots=True)
class PrototypeConfiguration:
    """Everything one parameter file gives a closed loop.

    Attributes:
        path: The parameter file (the node's, in a live run).
        params: The vehicle simulated, and what the estimator believes.
        estimator: The node's ``estimator.*`` settings.
        controller: The ``controller.*`` group.
    """

    path: Path
    params: TractionParams
    estimator: EstimatorSettings
    controller: ControllerSettings


def load_configuration(path: str | os.PathLike[str]) -> PrototypeConfiguration:
    """Read a ROS parameter file for the closed loop.

    Raises:
        ParameterFileError: The file, its physics or its ``estimator.*`` are invalid.
        ControllerSettingsError: Its ``controller.*`` group is invalid.
    """
    file_path = Path(path)
    flat = read_parameter_file(file_path)
    return PrototypeConfiguration(
        path=file_path, params=params_from_flat(flat, source=str(file_path)),
        estimator=settings_from_flat(flat, source=str(file_path)),
        controller=ControllerSettings.from_flat(flat, source=str(file_path)))


@dataclass(frozen=True, slots=True)
class LiveAgreement:
    """How a live run's node outputs compared with the in-process Estimator's.

    Attributes:
        compared: Control instants compared.
        mismatches: Instants at which any output differed in any bit.
        resends: Times an instant's inputs had to be sent again.
    """

    compared: int
    mismatches: int
    resends: int


@dataclass(frozen=True, slots=True)
class PrototypeRun:
    """One finished run.

    Attributes:
        run: Every control instant.
        metrics: Its launch metrics.
        bag: The bag written, None if none was asked for.
        plot: The PNG written, None if none was asked for.
        agreement: Live runs only: node against in-process outputs.
    """

    run: ClosedLoopRun
    metrics: LaunchMetrics
    bag: Path | None
    plot: Path | None
    agreement: LiveAgreement | None


def file_stem(scenario: PrototypeScenario, label: str) -> str:
    """``<scenario>-<controller>`` with anything but letters, digits, ``_`` and ``.`` as ``-``."""
    return f'{scenario.name}-{re.sub(r"[^A-Za-z0-9_.]+", "-", label).strip("-")}'


def with_duration(scenario: PrototypeScenario, duration_s: float | None) -> PrototypeScenario:
    """``scenario`` ending after ``duration_s`` instead (unchanged when None)."""
    if duration_s is None:
        return scenario
    return dataclasses.replace(scenario, scenario=dataclasses.replace(
        scenario.scenario, duration_s=duration_s))


def prototype_run(scenario: PrototypeScenario, configuration: PrototypeConfiguration,
                  factory: ControllerFactory, *, label: str, live: bool = False,
                  out_dir: str | os.PathLike[str] | None = None, plot: bool = True,
                  progress: Callable[[float], None] | None = None) -> PrototypeRun:
    """Run one controller on one scenario; write its bag and plot into ``out_dir``.

    In a live run the node (started here, on ``configuration.path``) is the estimator the loop
    obeys, and the in-process Estimator shadows it to check that both agree.

    Raises:
        PrototypeError: A controller failure.
        LiveRunError: A live run whose node did not start, match or answer (NodeRefusedError
            when it refused its parameter file).
        BagError: The bag cannot be written.
    """
    controller = factory(configuration.controller)
    agreement = None
    if live:
        from tract_estimator.prototype.live import ShadowedLink, live_link

        with live_link(configuration.path) as node_link:
            link = ShadowedLink(node_link, InProcessLink(configuration.params,
                                                         configuration.estimator))
            run = run_closed_loop(scenario, configuration.params, controller, label=label,
                                  link=link, live=True, progress=progress)
        agreement = LiveAgreement(compared=link.compared, mismatches=link.mismatches,
                                  resends=node_link.resends)
    else:
        run = run_closed_loop(
            scenario, configuration.params, controller, label=label,
            link=InProcessLink(configuration.params, configuration.estimator),
            progress=progress)
    metrics = launch_metrics(run, target_slip=configuration.controller.target_slip)
    bag = png = None
    if out_dir is not None:
        folder = Path(out_dir)  # created by the writers, as each output is checked
        stem = file_stem(scenario, label)
        bag = write_run_bag(run, folder / f'{stem}.mcap')
        if plot:
            from tract_estimator.prototype.plot import plot_run  # matplotlib loads slowly

            png = plot_run(run, folder / f'{stem}.png',
                           target_slip=configuration.controller.target_slip)
    return PrototypeRun(run=run, metrics=metrics, bag=bag, plot=png, agreement=agreement)
