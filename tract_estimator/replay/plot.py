"""One PNG of a replay: speed and gear, forces, margin, slip, friction, loads, cap and torque.

Truth from the bag, where present, is drawn dashed over the estimate (and said so on the axes
only then). Uses matplotlib's Agg backend, so no display is needed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from tract_estimator.bag.output import OutputSet, atomic_output
from tract_estimator.core.loads import WHEEL_NAMES
from tract_estimator.core.slip import drive_slip
from tract_estimator.replay.summary import DEFAULT_SLIP_THRESHOLD
from tract_estimator.replay.tables import ReplayLog, Table

SLIP_AXIS_FLOOR = 1.0
"""The slip axis ends at the larger of this and three thresholds: a spinning wheel's slip runs
far beyond (to 10 and more) and is clipped, so that the threshold stays readable."""
COINCIDE_FRACTION = 0.005
"""Two limit curves closer than this fraction of the larger one everywhere are said to
coincide (one would hide the other)."""
_REAR_DRIVE = (False, False, True, True)

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _times(log: ReplayLog, table: Table) -> list[float]:
    return [log.time_s(row[1]) for row in table.rows]


def _coincide(first: list[float], second: list[float]) -> bool:
    if not first or len(first) != len(second):
        return False
    scale = max(max(abs(value) for value in (*first, *second)), 1e-9)
    return all(abs(a - b) <= COINCIDE_FRACTION * scale for a, b in zip(first, second, strict=True)
               if math.isfinite(a) and math.isfinite(b))


def plot_replay(log: ReplayLog, path: str | Path, *, title: str = '', params_file: str = '',
                live: bool = False,
                driven_wheels: tuple[bool, bool, bool, bool] = _REAR_DRIVE,
                slip_threshold: float = DEFAULT_SLIP_THRESHOLD,
                output_set: OutputSet | None = None) -> Path:
    """Draw the replay in ``log`` into the PNG ``path`` and return it.

    The file appears only when complete (staged in ``output_set`` when given). The other
    arguments are those of :func:`draw_replay`.
    """
    figure = draw_replay(log, title=title, params_file=params_file, live=live,
                         driven_wheels=driven_wheels, slip_threshold=slip_threshold)
    import matplotlib.pyplot as plt  # after draw_replay, which chooses the Agg backend

    target = Path(path)
    try:
        with atomic_output(target, output_set=output_set) as temp:
            figure.savefig(temp, dpi=100, format=target.suffix.lstrip('.') or 'png')
    finally:
        plt.close(figure)
    return target


def draw_replay(log: ReplayLog, *, title: str = '', params_file: str = '', live: bool = False,
                driven_wheels: tuple[bool, bool, bool, bool] = _REAR_DRIVE,
                slip_threshold: float = DEFAULT_SLIP_THRESHOLD) -> Figure:
    """The replay in ``log`` as a matplotlib figure of seven panels (the caller closes it).

    Args:
        log: The replay's tables.
        title: The first title line, usually the bag.
        params_file: The parameter file, named in the title.
        live: Whether the replay ran through the node process (said in the title).
        driven_wheels: Which wheels the slip panel shows, front_left .. rear_right.
        slip_threshold: The summary's wheelspin threshold, drawn on the slip panel.
    """
    import matplotlib  # here, not at the top: only plots need it and it is slow to load

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    state, loads, cap = (log.tables[name] for name in ('traction_state', 'wheel_loads',
                                                       'torque_cap'))
    friction = log.tables['friction_estimate']
    true_state, true_loads = log.tables['truth/traction_state'], log.tables['truth/wheel_loads']
    has_truth = bool(true_state.rows)
    time = _times(log, state)
    figure, axes = plt.subplots(7, 1, figsize=(10, 18), sharex=True,
                                gridspec_kw={'height_ratios': (1, 1.2, 0.8, 1, 1, 1, 1)})
    speed, force, margin, slip, mu, load, torque = axes

    speed.plot(time, state.column('speed_mps'), label='estimate')
    if has_truth:
        speed.plot(_times(log, true_state), true_state.column('speed_mps'), '--',
                   label='truth')
    speed.set_ylabel('speed [m/s]')
    gear_axis = speed.twinx()
    gear_axis.step(_times(log, cap), cap.column('gear'), where='post', color='tab:gray',
                   linewidth=1.0, label='gear (right axis)')
    gear_axis.set_ylabel('gear')
    gears = [int(value) for value in cap.column('gear')] or [0]
    gear_axis.set_yticks(range(min(gears), max(gears) + 1))
    gear_axis.set_ylim(min(gears) - 0.5, max(gears) + 0.5)
    lines, labels = speed.get_legend_handles_labels()
    gear_lines, gear_labels = gear_axis.get_legend_handles_labels()
    speed.legend(lines + gear_lines, labels + gear_labels, loc='upper left', fontsize='small')

    limit = state.column('traction_limit_n')
    force.plot(time, state.column('drive_force_n'), color='tab:blue', label='drive force')
    force.plot(time, limit, color='tab:orange', linewidth=2.4, label='traction limit')
    if has_truth:
        true_time = _times(log, true_state)
        true_limit = true_state.column('traction_limit_n')
        force.plot(true_time, true_state.column('drive_force_n'), '--', color='tab:green',
                   label='true ground force')
        same = _coincide(limit, true_limit)
        force.plot(true_time, true_limit, linestyle=(0, (1, 1.5)), color='black',
                   linewidth=1.2,
                   label='limit at true mu' + (' (coincides with the traction limit)'
                                               if same else ''))
    force.set_ylabel('force [N]')

    margin.plot(time, state.column('margin'), label='margin')
    margin.axhline(0.0, color='black', linewidth=0.8)
    margin.set_ylabel('margin [-]')
    margin.set_ylim(-1.0, 1.05)

    ceiling = max(SLIP_AXIS_FLOOR, 3.0 * slip_threshold)
    gear_per_output = cap.column('gear')
    for index, wheel in enumerate(WHEEL_NAMES):
        if not driven_wheels[index]:
            continue
        column = f'slip_ratio_{wheel}'
        only = tuple(position == index for position in range(4))
        values = [min(drive_slip((value,) * 4, only, int(gear)), ceiling)
                  for value, gear in zip(state.column(column), gear_per_output, strict=True)]
        line, = slip.plot(time, values, label=wheel.replace('_', ' '))
        if has_truth:
            true_gears = gear_per_output if len(true_state.rows) == len(state.rows) else (
                [1] * len(true_state.rows))
            slip.plot(true_time, [min(drive_slip((value,) * 4, only, int(gear)), ceiling)
                                  for value, gear in zip(true_state.column(column), true_gears,
                                                         strict=True)],
                      '--', color=line.get_color(), linewidth=0.8)
    slip.axhline(slip_threshold, color='tab:red', linewidth=1.0, linestyle='-.',
                 label=f'threshold {slip_threshold:g}')
    slip.set_ylim(-0.05 * ceiling, ceiling * 1.05)
    slip.set_ylabel(f'driven-wheel slip [-]\n(clipped at {ceiling:g}'
                    + ('; dashed: truth)' if has_truth else ')'))

    estimate = friction.column('friction_coefficient')
    sigma = friction.column('friction_std')
    friction_time = _times(log, friction)
    mu.fill_between(friction_time, [value - spread for value, spread in zip(estimate, sigma,
                                                                             strict=True)],
                    [value + spread for value, spread in zip(estimate, sigma, strict=True)],
                    color='tab:blue', alpha=0.2, linewidth=0, label='estimate +- 1 sigma')
    mu.plot(friction_time, estimate, color='tab:blue', label='friction estimate')
    mu.plot(friction_time, friction.column('lower_bound'), ':', color='tab:gray',
            label='lower bound')
    if has_truth:
        mu.plot(true_time, true_state.column('friction_coefficient'), '--', color='black',
                linewidth=1.0, label='true mu')
    mu.set_ylabel('friction coefficient [-]')
    mu.set_ylim(bottom=0.0)

    for wheel in WHEEL_NAMES:
        line, = load.plot(time, loads.column(f'{wheel}_n'), label=wheel.replace('_', ' '))
        if true_loads.rows:
            load.plot(_times(log, true_loads), true_loads.column(f'{wheel}_n'), '--',
                      color=line.get_color(), linewidth=0.8)
    load.set_ylabel('wheel load [N]' + ('\n(dashed: truth)' if true_loads.rows else ''))

    cap_time = _times(log, cap)
    engine = cap.column('engine_torque_nm')
    # The cap is inf in neutral and can be far above the torque: clipped to keep the scale.
    caps = cap.column('max_torque_nm')
    largest = max((abs(value) for value in engine), default=0.0) or 1.0
    top = min(max((value for value in caps if math.isfinite(value)), default=largest),
              3.0 * largest)
    clipped = any(value > top for value in caps)
    torque.plot(cap_time, engine, label='engine torque')
    torque.plot(cap_time, [min(value, top) for value in caps],
                label='torque cap' + (f' (clipped at {top:.0f})' if clipped else ''))
    torque.set_ylabel('torque [N m]')
    torque.set_xlabel('time [s]')

    for axis in axes:
        axis.grid(True, alpha=0.3)
        if axis is not speed:
            axis.legend(loc='best', fontsize='small')
    mode = 'live: through the node process over DDS' if live else 'offline, in process'
    heading = [title] if title else []
    heading.append(f'parameters {params_file}; {mode}' if params_file else mode)
    figure.suptitle('\n'.join(heading))
    figure.tight_layout(rect=(0.0, 0.0, 1.0, 0.975))
    return figure
