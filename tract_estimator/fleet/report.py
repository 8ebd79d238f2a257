"""What a fleet run prints: a few lines over the tables, and the command that replays a bag."""

from __future__ import annotations

import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tract_estimator.fleet.tables import final_paths
from tract_estimator.replay.summary import DEFAULT_SLIP_THRESHOLD, EventKind

if TYPE_CHECKING:
    import pyarrow as pa

    from tract_estimator.fleet.run import FleetResult, FleetSettings

LISTED_ERRORS = 5
"""Error rows named in the text; the table has them all."""


def bags_text(count: int) -> str:
    """``1 bag``, ``2 bags``."""
    return f'{count} bag' if count == 1 else f'{count} bags'


def replay_command(row: dict[str, Any], settings: FleetSettings) -> str:
    """The ``tract replay`` command that reproduces one bag's row, with a plot of it."""
    stem = Path(str(row['bag']).split('://', 1)[-1].rstrip('/')).name.removesuffix('.mcap')
    words = ['tract', 'replay', str(row['bag_path']), '--params', str(row['params_path']),
             '--out', f'replay/{stem}.mcap', '--plot', f'replay/{stem}.png']
    if settings.namespace is not None:
        words += ['--namespace', settings.namespace]
    for remap in settings.remaps:
        words += ['--remap', f'{remap.source}:={remap.target}']
    if settings.summary.slip_threshold != DEFAULT_SLIP_THRESHOLD:
        words += ['--slip-threshold', repr(settings.summary.slip_threshold)]
    return shlex.join(words)


def rows(table: pa.Table) -> list[dict[str, Any]]:
    """The table's rows as dicts."""
    result: list[dict[str, Any]] = table.to_pylist()
    return result


def worst_bags(bags: Sequence[dict[str, Any]], count: int) -> list[dict[str, Any]]:
    """The replayed bags with the lowest minimum margin (then the longest over the limit)."""
    replayed = [row for row in bags if not row['error'] and row['min_margin'] is not None]
    replayed.sort(key=lambda row: (row['min_margin'], -row['over_limit_s'], row['bag']))
    return replayed[:count]


def _lowest(bags: Sequence[dict[str, Any]], column: str, *,
            highest: bool = False) -> dict[str, Any] | None:
    candidates = [row for row in bags if row[column] is not None]
    if not candidates:
        return None
    pick = max if highest else min
    return pick(candidates, key=lambda row: row[column])


def format_text(result: FleetResult, settings: FleetSettings, *,
                overview: Path | None = None) -> str:
    """A few lines about the run and its tables for a terminal."""
    bags = rows(result.bags)
    errors = [row for row in bags if row['error']]
    replayed = len(bags) - len(errors)
    rate = (f' ({result.recorded_s / result.elapsed_s:,.0f}x real time)'
            if result.elapsed_s > 0 and result.recorded_s > 0 else '')
    lines = [f'fleet      {bags_text(len(bags))} in the tables: {replayed} replayed, '
             f'{len(errors)} not; this run {result.finished} of {result.jobs - result.skipped} '
             f'({result.skipped} already done) in {result.elapsed_s:.1f} s on '
             f'{result.cluster}' + (' (interrupted)' if result.interrupted else ''),
             f'recorded   {sum(row["duration_s"] or 0.0 for row in bags):.1f} s of bags; '
             f'{result.recorded_s:.1f} s replayed in this run{rate}']
    lowest = _lowest(bags, 'min_margin')
    if lowest is not None:
        over = [row for row in bags if (row['over_limit_s'] or 0.0) > 0.0]
        lines.append(f'margin     lowest {lowest["min_margin"]:.3f} in {lowest["bag"]} at '
                     f'{lowest["min_margin_time_s"]:.2f} s; {bags_text(len(over))} over the '
                     f'limit, {sum(row["over_limit_s"] for row in over):.2f} s in all')
    slip = _lowest(bags, 'peak_slip', highest=True)
    if slip is not None:
        spinning = [row for row in bags if (row['slip_above_threshold_s'] or 0.0) > 0.0]
        lines.append(f'slip       highest {slip["peak_slip"]:.3f} in {slip["bag"]}; '
                     f'{bags_text(len(spinning))} above {settings.summary.slip_threshold:g} for '
                     f'{sum(row["slip_above_threshold_s"] for row in spinning):.2f} s in all')
    identified = _lowest(bags, 'friction_identified_min')
    count = sum(row['friction_identification_count'] or 0 for row in bags)
    if identified is not None:
        with_any = sum(1 for row in bags if row['friction_identification_count'])
        lines.append(f'friction   {count} identifications in {bags_text(with_any)}; lowest '
                     f'{identified["friction_identified_min"]:.3f} in {identified["bag"]}')
    kinds = result.events.column('kind').to_pylist()
    lines.append('events     ' + ', '.join(f'{kinds.count(kind.value)} '
                                           f'{kind.value.replace("_", " ")}'
                                           for kind in EventKind))
    for row in errors[:LISTED_ERRORS]:
        lines.append(f'error      {row["error"]}')
    if len(errors) > LISTED_ERRORS:
        lines.append(f'           ... {len(errors) - LISTED_ERRORS} more (the error column)')
    worst = worst_bags(bags, 1)
    if worst:
        lines.append(f'worst      {replay_command(worst[0], settings)}')
    lines.append('tables     ' + ', '.join(str(path) for path in
                                           final_paths(settings.out_dir).values()))
    if overview is not None:
        lines.append(f'overview   {overview}')
    return '\n'.join(lines)
