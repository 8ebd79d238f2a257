"""``DIR/overview.html``: one self-contained page about a fleet run.

Histograms across the fleet of each bag's minimum margin and of the events' durations by kind
(one PNG drawn with matplotlib's Agg backend, embedded as a data URL), the worst bags with the
``tract replay`` command that reproduces each, and the bags that could not be replayed. No
script, no external resource: the page opens from a mail attachment or a shared folder.
"""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tract_estimator.bag.output import atomic_output
from tract_estimator.fleet.report import replay_command, rows, worst_bags
from tract_estimator.replay.summary import EventKind

if TYPE_CHECKING:
    from tract_estimator.fleet.run import FleetResult, FleetSettings

WORST_BAGS = 10
"""Bags listed as the worst."""
OVERVIEW_NAME = 'overview.html'

_STYLE = '''
body { font-family: sans-serif; margin: 2em; color: #222; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.number { text-align: right; font-variant-numeric: tabular-nums; }
code { font-size: 0.85em; }
img { max-width: 100%; }
'''


def _figure_png(bags: list[dict[str, Any]], events: list[dict[str, Any]],
                slip_threshold: float) -> bytes:
    """The two histograms as PNG bytes."""
    import matplotlib  # here: only the overview needs it, and it loads slowly

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figure, (margins, durations) = plt.subplots(1, 2, figsize=(12, 4.2))
    values = [row['min_margin'] for row in bags
              if row['min_margin'] is not None and math.isfinite(row['min_margin'])]
    if values:
        margins.hist(values, bins=min(40, max(5, len(values))), color='tab:blue')
        margins.axvline(0.0, color='black', linewidth=0.8)
    else:
        margins.text(0.5, 0.5, 'no bag replayed', ha='center', transform=margins.transAxes)
    margins.set_xlabel('minimum traction margin of the bag [-] (< 0: beyond the limit)')
    margins.set_ylabel('bags')
    margins.set_title(f'Minimum margin, {len(values)} bags')
    styles = {EventKind.OVER_LIMIT: 'tab:red', EventKind.WHEELSPIN: 'tab:orange',
              EventKind.FRICTION_DROP: 'tab:purple'}
    drawn = False
    every = [row['duration_s'] for row in events if row['duration_s'] > 0.0]
    if every:
        low, high = min(every), max(every)
        edges = [low * (high / low) ** (index / 30) for index in range(31)] if high > low else [
            low * 0.9, low * 1.1]
        for kind, color in styles.items():
            kind_values = [row['duration_s'] for row in events
                           if row['kind'] == kind.value and row['duration_s'] > 0.0]
            if kind_values:
                label = kind.value.replace('_', ' ')
                if kind is EventKind.WHEELSPIN:
                    label += f' (slip > {slip_threshold:g})'
                durations.hist(kind_values, bins=edges, histtype='step', linewidth=1.6,
                               color=color, label=f'{label}: {len(kind_values)}')
                drawn = True
        durations.set_xscale('log')
    if drawn:
        durations.legend(fontsize='small')
    else:
        durations.text(0.5, 0.5, 'no events', ha='center', transform=durations.transAxes)
    durations.set_xlabel('event duration [s]')
    durations.set_ylabel('events')
    durations.set_title(f'Event durations, {len(events)} events')
    for axis in (margins, durations):
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format='png', dpi=100)
    plt.close(figure)
    return buffer.getvalue()


def _cell(value: Any, digits: int = 3) -> str:
    if value is None:
        return ''
    if isinstance(value, float):
        return f'{value:.{digits}f}'
    return html.escape(str(value))


def render(result: FleetResult, settings: FleetSettings) -> str:
    """The page's HTML."""
    bags, events = rows(result.bags), rows(result.events)
    picture = base64.b64encode(_figure_png(bags, events, settings.summary.slip_threshold))
    errors = [row for row in bags if row['error']]
    parts = [
        '<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
        '<title>tract fleet overview</title>', f'<style>{_STYLE}</style></head><body>',
        '<h1>tract fleet overview</h1>',
        f'<p>{len(bags)} bags ({len(bags) - len(errors)} replayed, {len(errors)} not), '
        f'{len(events)} events; tables in <code>{html.escape(str(settings.out_dir))}</code>. '
        f'Slip threshold {settings.summary.slip_threshold:g}.</p>',
        f'<img alt="histograms of minimum margin and event durations" '
        f'src="data:image/png;base64,{picture.decode("ascii")}">',
        f'<h2>The {WORST_BAGS} worst bags by minimum margin</h2>',
        '<table><tr><th>bag</th><th>vehicle</th><th>min margin</th><th>at [s]</th>'
        '<th>over the limit [s]</th><th>peak slip</th><th>events</th>'
        '<th>reproduce</th></tr>',
    ]
    for row in worst_bags(bags, WORST_BAGS):
        count = sum(row[f'{kind.value}_events'] or 0 for kind in EventKind)
        parts.append(
            f'<tr><td>{_cell(row["bag"])}</td><td>{_cell(row["vehicle"])}</td>'
            f'<td class="number">{_cell(row["min_margin"])}</td>'
            f'<td class="number">{_cell(row["min_margin_time_s"], 2)}</td>'
            f'<td class="number">{_cell(row["over_limit_s"], 2)}</td>'
            f'<td class="number">{_cell(row["peak_slip"])}</td>'
            f'<td class="number">{count}</td>'
            f'<td><code>{html.escape(replay_command(row, settings))}</code></td></tr>')
    parts.append('</table>')
    if errors:
        parts.append(f'<h2>Bags not replayed ({len(errors)})</h2>'
                     '<table><tr><th>bag</th><th>error</th></tr>')
        parts.extend(f'<tr><td>{_cell(row["bag"])}</td><td>{_cell(row["error"])}</td></tr>'
                     for row in errors)
        parts.append('</table>')
    parts.append('</body></html>')
    return '\n'.join(parts) + '\n'


def write_overview(result: FleetResult, settings: FleetSettings) -> Path:
    """Write ``overview.html`` into the run's folder (renamed into place when complete)."""
    path = settings.out_dir / OVERVIEW_NAME
    page = render(result, settings)
    with atomic_output(path) as temp:
        temp.write_text(page, encoding='utf-8')
    return path
