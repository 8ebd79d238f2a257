"""One PNG of a replay: speed, drive force against limit, margin, loads, cap against torque.

Truth from the bag, where present, is drawn dashed over the estimate. Uses matplotlib's Agg
backend, so no display is needed.
"""

from __future__ import annotations

from pathlib import Path

from tract_estimator.bag.output import OutputSet, atomic_output
from tract_estimator.core.loads import WHEEL_NAMES
from tract_estimator.replay.tables import ReplayLog, Table


def _times(log: ReplayLog, table: Table) -> list[float]:
    return [log.time_s(row[1]) for row in table.rows]


def plot_replay(log: ReplayLog, path: str | Path, *, title: str = '',
                output_set: OutputSet | None = None) -> Path:
    """Draw the replay in ``log`` into the PNG ``path`` and return it.

    The file appears only when complete (staged in ``output_set`` when given).
    """
    import matplotlib  # here, not at the top: only plots need it and it is slow to load

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    state, loads, cap = (log.tables[name] for name in ('traction_state', 'wheel_loads',
                                                       'torque_cap'))
    true_state, true_loads = log.tables['truth/traction_state'], log.tables['truth/wheel_loads']
    time = _times(log, state)
    figure, axes = plt.subplots(5, 1, figsize=(10, 13), sharex=True)
    speed, force, margin, load, torque = axes

    speed.plot(time, state.column('speed_mps'), label='estimate')
    if true_state.rows:
        speed.plot(_times(log, true_state), true_state.column('speed_mps'), '--',
                   label='truth')
    speed.set_ylabel('speed [m/s]')

    force.plot(time, state.column('drive_force_n'), label='drive force')
    force.plot(time, state.column('traction_limit_n'), label='traction limit')
    if true_state.rows:
        true_time = _times(log, true_state)
        force.plot(true_time, true_state.column('drive_force_n'), '--',
                   label='true ground force')
        force.plot(true_time, true_state.column('traction_limit_n'), ':',
                   label='limit at true mu')
    force.set_ylabel('force [N]')

    margin.plot(time, state.column('margin'), label='margin')
    margin.axhline(0.0, color='black', linewidth=0.8)
    margin.set_ylabel('margin [-]')
    margin.set_ylim(-1.0, 1.05)

    for wheel in WHEEL_NAMES:
        line, = load.plot(time, loads.column(f'{wheel}_n'), label=wheel)
        if true_loads.rows:
            load.plot(_times(log, true_loads), true_loads.column(f'{wheel}_n'), '--',
                      color=line.get_color(), linewidth=0.8)
    load.set_ylabel('wheel load [N]\n(dashed: truth)')

    cap_time = _times(log, cap)
    torque.plot(cap_time, cap.column('engine_torque_nm'), label='engine torque')
    torque.plot(cap_time, cap.column('max_torque_nm'), label='torque cap')
    torque.set_ylabel('torque [N m]')
    torque.set_xlabel('time [s]')

    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(loc='upper right', fontsize='small')
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    target = Path(path)
    try:
        with atomic_output(target, output_set=output_set) as temp:
            figure.savefig(temp, dpi=100, format=target.suffix.lstrip('.') or 'png')
    finally:
        plt.close(figure)
    return target
