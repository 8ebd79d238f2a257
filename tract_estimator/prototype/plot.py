"""One PNG per closed-loop run: speed, torques, driven-wheel slip, force against the limit.

Uses matplotlib's Agg backend, so no display is needed.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from tract_estimator.bag.output import atomic_output
from tract_estimator.prototype.metrics import driven_slip

if TYPE_CHECKING:
    from tract_estimator.prototype.loop import ClosedLoopRun

_SLIP_AXIS_MAX = 0.5
"""Upper end of the slip axis: a spinning wheel's slip runs far beyond, and is clipped."""


def plot_run(run: ClosedLoopRun, path: str | Path, *, target_slip: float) -> Path:
    """Draw ``run`` into the PNG ``path`` and return it; the file appears only when complete."""
    import matplotlib  # here, not at the top: only plots need it and it is slow to load

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    samples = run.samples
    time = [sample.time_s for sample in samples]
    figure, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    speed, torque, slip, force = axes

    speed.plot(time, [s.sim.speed_mps for s in samples], label='true speed')
    speed.plot(time, [s.state.speed_mps for s in samples], '--', label='estimated speed')
    speed.axhline(run.scenario.target_speed_mps, color='black', linewidth=0.8,
                  label='target')
    speed.set_ylabel('speed [m/s]')

    # The cap is inf in neutral and can be far above the request: clipped to keep the scale.
    ceiling = 1.2 * max((s.driver_torque_nm for s in samples), default=1.0)
    cap = [min(s.state.torque_cap_nm, ceiling) for s in samples]
    torque.plot(time, [s.driver_torque_nm for s in samples], label='driver request')
    torque.plot(time, cap, label='published cap')
    torque.plot(time, [s.command_nm for s in samples], label='controller command')
    torque.plot(time, [s.sim.engine_torque_nm for s in samples], ':', label='delivered')
    torque.set_ylabel('torque [N m]')

    slip.plot(time, [min(driven_slip(s, run.driven_wheels), _SLIP_AXIS_MAX) for s in samples],
              label='driven wheels, true (max)')
    estimated = [min(max(value for value, driven in zip(s.state.slip_ratio, run.driven_wheels,
                                                        strict=True) if driven),
                     _SLIP_AXIS_MAX) for s in samples]
    slip.plot(time, estimated, '--', label='driven wheels, estimated (max)')
    slip.axhline(target_slip, color='black', linewidth=0.8, label='target')
    slip.set_ylabel(f'slip ratio [-]\n(clipped at {_SLIP_AXIS_MAX:g})')
    slip.set_ylim(-0.02, _SLIP_AXIS_MAX * 1.05)

    force.plot(time, [s.sim.drive_force_n for s in samples], label='true drive force')
    force.plot(time, [s.sim.traction_limit_n for s in samples], label='true limit')
    force.plot(time, [s.state.traction_limit_n for s in samples], '--',
               label='estimated limit')
    force.set_ylabel('force [N]')
    force.set_xlabel('time [s]')

    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(loc='best', fontsize='small')
    mode = 'node through DDS' if run.live else 'in process'
    figure.suptitle(f'{run.scenario.name}, controller {run.controller} (estimator {mode})')
    figure.tight_layout()
    target = Path(path)
    try:
        with atomic_output(target) as temp:
            figure.savefig(temp, dpi=100, format=target.suffix.lstrip('.') or 'png')
    finally:
        plt.close(figure)
    return target
