"""The closed loop: driver, controller, simulated car and estimator, in lock-step at 100 Hz.

Every output period (``SimSettings.output_period_s``, 10 ms by default), at ``t_k``:

1. the simulated car's sensors are sampled: the engine torque it delivered over the last
   integration step, the gear, the four wheel speeds (and the simulator's truth);
2. the estimator is given them in the node's order (torque, gear, wheel speeds), all stamped
   ``t_k``, and answers with its outputs for that stamp: in process
   (:class:`InProcessLink`, the runtime :class:`~tract_estimator.runtime.Estimator`) or
   through DDS from the real node (:class:`tract_estimator.prototype.live.LiveLink`);
3. the controller gets the driver's request at ``t_k``, the wheel speeds and the estimator's
   outputs, and returns a torque command;
4. the car is integrated to ``t_{k+1}`` (10 steps of 1 ms) with the command held; the
   gearbox's shift torque cut (``GearSchedule.torque_factor``) and the rev limiter act on it
   at every step, downstream of the controller, as a gearbox and an engine ECU would.

The gear is sent on every change and every ``SimSettings.gear_period_s`` (as recorded bags
have it). The run ends at the first sample whose true speed reaches the scenario's target, or
at its duration. Nothing depends on the wall clock: the same inputs give the same run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from tract_estimator.core.model import VehicleModel
from tract_estimator.prototype.controllers import (
    ControlInput,
    EstimatorState,
    TorqueController,
)
from tract_estimator.prototype.errors import PrototypeError
from tract_estimator.runtime import (
    Estimator,
    EstimatorSettings,
    GearSample,
    TorqueSample,
    WheelQuad,
    WheelSpeedSample,
)
from tract_estimator.sim.record import SIM_EPOCH_NS, GearReport
from tract_estimator.sim.vehicle import LongitudinalSimulator, SimSample, SimSettings

if TYPE_CHECKING:
    from tract_estimator.core.params import TractionParams
    from tract_estimator.prototype.scenarios import PrototypeScenario


class EstimatorLink(Protocol):
    """Where the loop's estimator runs: one exchange per output period."""

    def exchange(self, stamp_ns: int, torque_nm: float, gear: int | None,
                 wheel_speeds_radps: WheelQuad) -> EstimatorState:
        """Give the inputs of one instant (gear None when not sent) and return the outputs.

        Args:
            stamp_ns: Header stamp of all three inputs [ns].
            torque_nm: Engine torque the car reports [N m].
            gear: Gear, or None when this instant sends no gear message.
            wheel_speeds_radps: Wheel speeds [rad/s].
        """
        ...


class InProcessLink:
    """The runtime Estimator in this process: exactly what the node runs per message.

    Args:
        params: What the estimator believes (the parameter file).
        settings: The node's ``estimator.*`` settings.
    """

    def __init__(self, params: TractionParams, settings: EstimatorSettings | None = None,
                 ) -> None:
        """Create the estimator."""
        self.estimator = Estimator(params, settings or EstimatorSettings())

    def exchange(self, stamp_ns: int, torque_nm: float, gear: int | None,
                 wheel_speeds_radps: WheelQuad) -> EstimatorState:
        """Feed the estimator as the node's callbacks would; its output for the wheel speeds."""
        estimator = self.estimator
        estimator.on_engine_torque(TorqueSample(stamp_ns=stamp_ns, torque_nm=torque_nm))
        if gear is not None:
            estimator.on_gear(GearSample(stamp_ns=stamp_ns, gear=gear))
        output = estimator.on_wheel_speeds(WheelSpeedSample(
            stamp_ns=stamp_ns, wheel_speeds_radps=wheel_speeds_radps))
        return output.record


@dataclass(frozen=True, slots=True)
class LoopSample:
    """One control instant of a run.

    Attributes:
        stamp_ns: Stamp of the inputs and outputs [ns] (``SIM_EPOCH_NS`` + time).
        driver_torque_nm: The driver's request [N m].
        command_nm: The controller's command, held until the next instant [N m].
        gear_sent: The gear message sent at this instant, None if none.
        sim: What the car's sensors and the simulator's truth say.
        state: The estimator's outputs for this instant.
    """

    stamp_ns: int
    driver_torque_nm: float
    command_nm: float
    gear_sent: int | None
    sim: SimSample
    state: EstimatorState

    @property
    def time_s(self) -> float:
        """Time since the start [s]."""
        return self.sim.time_s


@dataclass(frozen=True, slots=True)
class ClosedLoopRun:
    """Everything one run produced.

    Attributes:
        scenario: The scenario.
        controller: The controller's label (``none``, ``cap``, ``cap+slip``, or its path).
        params: The vehicle and what the estimator believed.
        settings: The simulator's settings.
        driven_wheels: Which wheels the engine drives.
        live: Whether the estimator was the node, through DDS.
        samples: One per control instant, from t = 0.
    """

    scenario: PrototypeScenario
    controller: str
    params: TractionParams
    settings: SimSettings
    driven_wheels: tuple[bool, bool, bool, bool]
    live: bool
    samples: tuple[LoopSample, ...]


def driven_wheels(params: TractionParams) -> tuple[bool, bool, bool, bool]:
    """Which of front_left, front_right, rear_left, rear_right the engine drives."""
    model = VehicleModel.from_params(params)
    front, rear = model.front.drive_share > 0.0, model.rear.drive_share > 0.0
    return (front, front, rear, rear)


def run_closed_loop(scenario: PrototypeScenario, params: TractionParams,
                    controller: TorqueController, *, label: str,
                    link: EstimatorLink | None = None, live: bool = False,
                    settings: SimSettings | None = None,
                    progress: Callable[[float], None] | None = None) -> ClosedLoopRun:
    """Drive ``scenario`` with ``controller`` in the loop; return every control instant.

    Args:
        scenario: Driver, gears, true friction, duration and target speed.
        params: The vehicle simulated, and what the estimator believes.
        controller: A fresh controller (it keeps state across calls).
        label: Name of the controller for tables and files.
        link: Where the estimator runs; an :class:`InProcessLink` on ``params`` when None.
        live: Whether ``link`` is the node through DDS (recorded in the run).
        settings: Simulator settings; the defaults when None.
        progress: Called with the simulated fraction of the duration now and then.

    Raises:
        PrototypeError: The controller returned a non-finite command.
        LiveRunError: From a live link, when the node does not answer.
    """
    sim_scenario = scenario.scenario
    simulator = LongitudinalSimulator(params, sim_scenario, settings)
    settings = simulator.settings
    link = link if link is not None else InProcessLink(params)
    steps_per_output = round(settings.output_period_s / settings.step_s)
    outputs = round(sim_scenario.duration_s / settings.output_period_s)
    gears_sent = GearReport(round(settings.gear_period_s * 1e9))
    gears, driver = sim_scenario.gears, sim_scenario.torque
    wheels = driven_wheels(params)
    gear = gears.gear(0.0)
    delivered_nm = 0.0
    samples: list[LoopSample] = []
    for index in range(outputs + 1):
        sample = simulator.sample(delivered_nm, gear)
        offset_ns = round(sample.time_s * 1e9)
        stamp_ns = SIM_EPOCH_NS + offset_ns
        gear_sent = sample.gear if gears_sent.due(offset_ns, sample.gear) else None
        state = link.exchange(stamp_ns, sample.engine_torque_nm, gear_sent,
                              sample.wheel_speeds_radps)
        driver_nm = driver.torque_nm(sample.time_s)
        command_nm = controller.torque_command_nm(ControlInput(
            time_s=sample.time_s, period_s=settings.output_period_s,
            driver_torque_nm=driver_nm, gear=sample.gear,
            wheel_speeds_radps=sample.wheel_speeds_radps, driven_wheels=wheels,
            state=state))
        if not isinstance(command_nm, float | int) or not math.isfinite(command_nm):
            raise PrototypeError(f'controller {label} returned {command_nm!r} at '
                                 f't = {sample.time_s:.2f} s: must be a finite number [N m]')
        command_nm = float(command_nm)
        samples.append(LoopSample(stamp_ns=stamp_ns, driver_torque_nm=driver_nm,
                                  command_nm=command_nm, gear_sent=gear_sent, sim=sample,
                                  state=state))
        if progress is not None and index % 100 == 0:
            progress(index / outputs)
        if index == outputs or sample.speed_mps >= scenario.target_speed_mps:
            break
        for _ in range(steps_per_output):
            time_s = simulator.time_s
            gear = gears.gear(time_s)
            delivered_nm = simulator.step(command_nm * gears.torque_factor(time_s), gear)
    if progress is not None:
        progress(1.0)
    return ClosedLoopRun(scenario=scenario, controller=label, params=params,
                         settings=settings, driven_wheels=wheels, live=live,
                         samples=tuple(samples))
