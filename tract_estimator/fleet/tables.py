"""The fleet's two tables: one row per bag, one row per event; written as they come in.

:data:`BAG_COLUMNS` and :data:`EVENT_COLUMNS` describe every column once (type, unit,
meaning, and the ``tract replay --json`` key it equals); ``docs/fleet.md`` lists them and a
test checks that it lists each. Rows are made from a task's outcome by :func:`bag_row` and
:func:`event_rows`.

A run writes its rows incrementally (:class:`PartWriter`): every few seconds the rows that came
in are written as a pair of Parquet part files in ``DIR/parts/``, events first, then bags, each
through the bag layer's staged outputs (:func:`~tract_estimator.bag.output.atomic_output`:
under a temporary name, renamed when complete). So an interrupted or killed run loses at most
the last few seconds, and ``--resume`` finds what is done. At the end, or after Ctrl-C,
:func:`merge` joins the previous tables (when resuming) and the parts into ``bags.parquet``,
``bags.csv``, ``events.parquet`` and ``events.csv`` (each renamed into place when complete),
sorted by bag and parameter file, and removes the parts. A bag's latest row wins, and its
events come from the same source as that row.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import pyarrow as pa
import pyarrow.parquet as pq

from tract_estimator.bag.output import PARTIAL_SUFFIX, atomic_output
from tract_estimator.messages.outputs import WHEEL_NAMES
from tract_estimator.replay.summary import EventKind

if TYPE_CHECKING:
    from tract_estimator.fleet.sources import BagJob
    from tract_estimator.fleet.task import BagOutcome

ColumnKind = Literal['string', 'int', 'float']

_ARROW_TYPES: dict[ColumnKind, pa.DataType] = {
    'string': pa.string(), 'int': pa.int64(), 'float': pa.float64()}

PARTS_FOLDER = 'parts'
BAGS_STEM = 'bags'
EVENTS_STEM = 'events'


@dataclass(frozen=True, slots=True)
class Column:
    """One column of a fleet table.

    Attributes:
        name: Column name.
        kind: ``string``, ``int`` (int64) or ``float`` (float64); empty cells are null.
        unit: Unit ('' for none, ``-`` for a ratio).
        meaning: What it holds.
        json_key: The ``tract replay --json`` key it equals ('' for none; dotted for nested).
    """

    name: str
    kind: ColumnKind
    unit: str
    meaning: str
    json_key: str = ''


def _wheel_columns() -> tuple[Column, ...]:
    columns = []
    for figure, unit, what in (('rms_n', 'N', 'RMS'), ('rms_pct', '%', 'RMS'),
                               ('max_n', 'N', 'largest'), ('max_pct', '%', 'largest')):
        for index, wheel in enumerate(WHEEL_NAMES):
            share = ' in % of its mean true load' if unit == '%' else ''
            columns.append(Column(
                f'load_{figure}_{wheel}', 'float', unit,
                f'{what} estimated minus true load of the {wheel.replace("_", " ")} wheel{share}'
                ' (null without truth)', f'load_errors[{index}].{figure}'))
    return tuple(columns)


KEY_COLUMNS: tuple[Column, ...] = (
    Column('bag', 'string', '', 'the bag as given (command line, folder, glob or manifest)'),
    Column('params', 'string', '', 'the parameter file as given'),
    Column('vehicle', 'string', '', "the manifest's vehicle cell ('' without one)"),
)
"""The first columns of both tables; a manifest's other columns follow them in the bag table."""

BAG_COLUMNS: tuple[Column, ...] = (
    *KEY_COLUMNS,
    Column('error', 'string', '', "why the bag could not be replayed, one line; '' when it was"),
    Column('bag_path', 'string', '', 'where the bag was read (a manifest path taken from its '
           'folder)', 'bag'),
    Column('params_path', 'string', '', 'where the parameter file was read'),
    Column('output', 'string', '', "the per-bag output bag (--out-dir); '' without", 'output'),
    Column('namespace', 'string', '', 'namespace of the inputs', 'namespace'),
    Column('duration_s', 'float', 's', 'span of the log times read', 'duration_s'),
    Column('engine_torque_messages', 'int', '', 'engine_torque messages read',
           'input_messages.engine_torque'),
    Column('gear_messages', 'int', '', 'gear messages read', 'input_messages.gear'),
    Column('wheel_speeds_messages', 'int', '', 'wheel_speeds messages read',
           'input_messages.wheel_speeds'),
    Column('copied_messages', 'int', '', 'messages copied through', 'copied_messages'),
    Column('outputs', 'int', '', 'output sets (one per wheel_speeds message)', 'outputs'),
    Column('ok_outputs', 'int', '', 'outputs with status OK', 'status_counts.ok'),
    Column('stale_outputs', 'int', '', 'outputs with status STALE', 'status_counts.stale'),
    Column('invalid_outputs', 'int', '', 'outputs with status INVALID',
           'status_counts.invalid'),
    Column('min_margin', 'float', '-', 'smallest traction margin of an OK output',
           'min_margin'),
    Column('min_margin_time_s', 'float', 's', 'when (since the first input stamp)',
           'min_margin_time_s'),
    Column('over_limit_s', 'float', 's', 'time with OK outputs beyond the limit (margin < 0)',
           'time_over_limit_s'),
    Column('cap_active_s', 'float', 's', 'time the torque cap was active', 'cap_active_s'),
    Column('slip_threshold', 'float', '-', 'the wheelspin threshold of the slip figures',
           'slip_threshold'),
    Column('peak_slip', 'float', '-', 'largest driven-wheel slip in the drive direction of an '
           'OK output', 'peak_slip'),
    Column('peak_slip_time_s', 'float', 's', 'when (since the first input stamp)',
           'peak_slip_time_s'),
    Column('slip_above_threshold_s', 'float', 's', 'time with OK outputs whose driven slip '
           'exceeds slip_threshold', 'slip_above_threshold_s'),
    Column('min_friction_coefficient', 'float', '-', 'lowest friction estimate of an OK '
           'output', 'min_friction_coefficient'),
    Column('friction_identification_count', 'int', '', 'stretches with friction source PEAK',
           'len(friction_identifications)'),
    Column('friction_identified_min', 'float', '-', 'lowest value identified (null without '
           'identifications)', 'min(friction_identifications[].friction_coefficient)'),
    Column('friction_identified_min_time_s', 'float', 's', 'when its stretch began',
           'friction_identifications[].time_s'),
    Column('friction_identifications', 'string', '', 'every identification as a JSON list '
           '(time_s, friction_coefficient, friction_std, source, '
           'previous_friction_coefficient, previous_source)', 'friction_identifications'),
    Column('over_limit_events', 'int', '', 'episodes over the limit', 'events[kind=over_limit]'),
    Column('wheelspin_events', 'int', '', 'episodes of wheelspin', 'events[kind=wheelspin]'),
    Column('friction_drop_events', 'int', '', 'episodes of a friction drop',
           'events[kind=friction_drop]'),
    Column('truth_compared', 'int', '', 'OK outputs compared with a truth load sample (0 '
           'without truth)', 'truth_compared'),
    Column('load_rms_pct_max', 'float', '%', 'the largest of the four load_rms_pct_* (null '
           'without truth)', 'max(load_errors[].rms_pct)'),
    *_wheel_columns(),
    Column('replay_s', 'float', 's', 'wall time of the task on its worker (not in --json: '
           'the run, not the bag)'),
)
"""Every column of ``bags.parquet`` and ``bags.csv``, in order (manifest columns after
``vehicle``)."""

EVENT_COLUMNS: tuple[Column, ...] = (
    *KEY_COLUMNS,
    Column('event', 'int', '', "the event's position in the bag's events (0 first)"),
    Column('kind', 'string', '', 'over_limit, wheelspin or friction_drop', 'events[].kind'),
    Column('start_s', 'float', 's', 'stamp of its first output (since the first input stamp)',
           'events[].start_s'),
    Column('end_s', 'float', 's', 'stamp of the output after its last one (the last stamp '
           'plus the median period at the end of the bag)', 'events[].end_s'),
    Column('duration_s', 'float', 's', 'end - start', 'events[].duration_s'),
    Column('outputs', 'int', '', 'outputs in it', 'events[].outputs'),
    Column('gear', 'int', '', 'gear of its first output', 'events[].gear'),
    Column('speed_mps', 'float', 'm/s', 'speed estimate at its first output',
           'events[].speed_mps'),
    Column('min_margin', 'float', '-', 'smallest traction margin during it',
           'events[].min_margin'),
    Column('peak_slip', 'float', '-', 'largest driven-wheel slip during it',
           'events[].peak_slip'),
    Column('friction_coefficient', 'float', '-', 'lowest friction estimate during it',
           'events[].friction_coefficient'),
    Column('friction_std', 'float', '-', 'its 1-sigma', 'events[].friction_std'),
)
"""Every column of ``events.parquet`` and ``events.csv``, in order."""

RESERVED_NAMES = frozenset(column.name for column in (*BAG_COLUMNS, *EVENT_COLUMNS))
"""Names a manifest column may not have."""


def bag_schema(extra: Sequence[str] = ()) -> pa.Schema:
    """The Arrow schema of the bag table, with the manifest's other columns after vehicle."""
    fields = [pa.field(column.name, _ARROW_TYPES[column.kind]) for column in BAG_COLUMNS]
    position = len(KEY_COLUMNS)
    fields[position:position] = [pa.field(name, pa.string()) for name in extra]
    return pa.schema(fields)


EVENT_SCHEMA = pa.schema([pa.field(column.name, _ARROW_TYPES[column.kind])
                          for column in EVENT_COLUMNS])


def _key_cells(job: BagJob) -> dict[str, Any]:
    return {'bag': job.bag, 'params': job.params, 'vehicle': job.vehicle}


def bag_row(outcome: BagOutcome) -> dict[str, Any]:
    """The bag table's row of one task's outcome (nulls where the bag was not replayed)."""
    job = outcome.job
    row: dict[str, Any] = {column.name: None for column in BAG_COLUMNS}
    row.update(_key_cells(job))
    row.update(job.extra)
    row.update(error=outcome.error, bag_path=job.bag_path, params_path=job.params_path,
               replay_s=outcome.replay_s)
    summary = outcome.summary
    if summary is None:
        return row
    identified = min(summary.friction_identifications,
                     key=lambda item: item.friction_coefficient, default=None)
    counts = summary.event_counts()
    row.update(
        output=summary.output, namespace=summary.namespace, duration_s=summary.duration_s,
        engine_torque_messages=summary.input_messages['engine_torque'],
        gear_messages=summary.input_messages['gear'],
        wheel_speeds_messages=summary.input_messages['wheel_speeds'],
        copied_messages=summary.copied_messages, outputs=summary.outputs,
        ok_outputs=summary.status_counts['ok'], stale_outputs=summary.status_counts['stale'],
        invalid_outputs=summary.status_counts['invalid'], min_margin=summary.min_margin,
        min_margin_time_s=summary.min_margin_time_s, over_limit_s=summary.time_over_limit_s,
        cap_active_s=summary.cap_active_s, slip_threshold=summary.slip_threshold,
        peak_slip=summary.peak_slip, peak_slip_time_s=summary.peak_slip_time_s,
        slip_above_threshold_s=summary.slip_above_threshold_s,
        min_friction_coefficient=summary.min_friction_coefficient,
        friction_identification_count=len(summary.friction_identifications),
        friction_identified_min=None if identified is None else identified.friction_coefficient,
        friction_identified_min_time_s=None if identified is None else identified.time_s,
        friction_identifications=json.dumps(
            [_plain(asdict(item)) for item in summary.friction_identifications]),
        over_limit_events=counts[EventKind.OVER_LIMIT],
        wheelspin_events=counts[EventKind.WHEELSPIN],
        friction_drop_events=counts[EventKind.FRICTION_DROP],
        truth_compared=summary.truth_compared,
        load_rms_pct_max=max((error.rms_pct for error in summary.load_errors), default=None))
    for error in summary.load_errors:
        for figure in ('rms_n', 'rms_pct', 'max_n', 'max_pct'):
            row[f'load_{figure}_{error.wheel}'] = getattr(error, figure)
    return row


def _plain(value: Any) -> Any:
    """JSON-compatible: non-finite floats as strings, as ``tract replay --json`` prints them."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    return value


def event_rows(outcome: BagOutcome) -> list[dict[str, Any]]:
    """The events table's rows of one task's outcome (none when the bag was not replayed)."""
    if outcome.summary is None:
        return []
    keys = _key_cells(outcome.job)
    return [{**keys, 'event': index, **asdict(event)}
            for index, event in enumerate(outcome.summary.events)]


def _write_parquet(table: pa.Table, path: Path) -> None:
    with atomic_output(path) as temp:
        pq.write_table(table, temp)


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ''
    if isinstance(value, float):
        return repr(value)
    return value


def _write_csv(table: pa.Table, path: Path) -> None:
    """CSV with a header row; floats as Python's shortest round-trip text, nulls empty."""
    with atomic_output(path) as temp, temp.open('w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(table.column_names)
        for batch in table.to_batches(max_chunksize=4096):
            columns = [column.to_pylist() for column in batch.columns]
            writer.writerows([_csv_cell(value) for value in row]
                             for row in zip(*columns, strict=True))


def _run_id() -> str:
    """Sortable by start time: parts of a later run sort after an earlier run's."""
    return f'{time.time_ns():020d}-{os.getpid()}'


class PartWriter:
    """Collects rows and writes them as Parquet part files now and then.

    Args:
        out_dir: The run's output folder; the parts go into ``out_dir/parts``.
        schema: The bag table's schema (with the manifest's columns).
        every_s: Write a part when this much time has passed since the last one [s].
        every_rows: ... or when this many bag rows are waiting.
    """

    def __init__(self, out_dir: Path, schema: pa.Schema, *, every_s: float = 2.0,
                 every_rows: int = 200) -> None:
        """Prepare ``out_dir/parts``; nothing is written before the first rows."""
        self.folder = out_dir / PARTS_FOLDER
        self.folder.mkdir(parents=True, exist_ok=True)
        self.schema = schema
        self.every_s, self.every_rows = every_s, every_rows
        self._run = _run_id()
        self._number = 0
        self._bags: list[dict[str, Any]] = []
        self._events: list[dict[str, Any]] = []
        self._last = time.monotonic()
        self.rows_written = 0

    def add(self, outcome: BagOutcome) -> None:
        """Take one outcome's rows; write a part when enough time or rows have gathered."""
        self._bags.append(bag_row(outcome))
        self._events.extend(event_rows(outcome))
        if (len(self._bags) >= self.every_rows
                or time.monotonic() - self._last >= self.every_s):
            self.flush()

    def flush(self) -> None:
        """Write the waiting rows as one pair of part files (events first, then bags)."""
        self._last = time.monotonic()
        if not self._bags:
            return
        self._number += 1
        name = f'{self._run}-{self._number:06d}.parquet'
        _write_parquet(pa.Table.from_pylist(self._events, schema=EVENT_SCHEMA),
                       self.folder / f'{EVENTS_STEM}-{name}')
        _write_parquet(pa.Table.from_pylist(self._bags, schema=self.schema),
                       self.folder / f'{BAGS_STEM}-{name}')
        self.rows_written += len(self._bags)
        self._bags, self._events = [], []


def _bag_parts(out_dir: Path) -> list[Path]:
    """Bag part files whose events part exists, oldest first (a lone one was cut short)."""
    folder = out_dir / PARTS_FOLDER
    if not folder.is_dir():
        return []
    return sorted(path for path in folder.glob(f'{BAGS_STEM}-*.parquet')
                  if (folder / f'{EVENTS_STEM}-{path.name[len(BAGS_STEM) + 1:]}').is_file())


def _events_part(bag_part: Path) -> Path:
    return bag_part.with_name(f'{EVENTS_STEM}-{bag_part.name[len(BAGS_STEM) + 1:]}')


def final_paths(out_dir: Path) -> dict[str, Path]:
    """The four tables of a run, by file name."""
    return {name: out_dir / name for name in (f'{BAGS_STEM}.parquet', f'{BAGS_STEM}.csv',
                                              f'{EVENTS_STEM}.parquet', f'{EVENTS_STEM}.csv')}


def _sources(out_dir: Path, *, include_final: bool) -> Iterator[tuple[Path, Path]]:
    """(bags, events) Parquet files, oldest first: the previous tables, then the parts."""
    final = final_paths(out_dir)
    bags, events = final[f'{BAGS_STEM}.parquet'], final[f'{EVENTS_STEM}.parquet']
    if include_final and bags.is_file() and events.is_file():
        yield bags, events
    for part in _bag_parts(out_dir):
        yield part, _events_part(part)


def replayed_keys(out_dir: Path) -> set[tuple[str, str]]:
    """The (bag, params) of every bag already replayed without error, for ``--resume``."""
    done: dict[tuple[str, str], bool] = {}
    for bags, _ in _sources(out_dir, include_final=True):
        table = pq.read_table(bags, columns=['bag', 'params', 'error'])
        for bag, params, error in zip(*(table.column(name).to_pylist()
                                        for name in ('bag', 'params', 'error')), strict=True):
            done[(bag, params)] = not error
    return {key for key, replayed in done.items() if replayed}


def clear_parts(out_dir: Path) -> None:
    """Remove the part files of an earlier run (a run without ``--resume`` starts afresh)."""
    folder = out_dir / PARTS_FOLDER
    if folder.is_dir():
        for path in folder.iterdir():
            if path.name.endswith(('.parquet', PARTIAL_SUFFIX)):
                path.unlink()


def _concat(tables: Sequence[pa.Table], schema: pa.Schema) -> pa.Table:
    if not tables:
        return schema.empty_table()
    return pa.concat_tables(tables, promote_options='default')


def _sorted(table: pa.Table, keys: Iterable[str]) -> pa.Table:
    return table.sort_by([(name, 'ascending') for name in keys])


def merge(out_dir: Path, schema: pa.Schema, *, include_final: bool) -> tuple[pa.Table, pa.Table]:
    """Write the four tables from the previous ones (if ``include_final``) and the parts.

    Each bag keeps its latest row, and the events of the same source as that row. The parts
    are removed once all four files are in place. Returns the bag and event tables.
    """
    bag_tables: list[pa.Table] = []
    event_tables: list[pa.Table] = []
    chosen: dict[tuple[str, str], int] = {}
    for index, (bags, events) in enumerate(_sources(out_dir, include_final=include_final)):
        table = pq.read_table(bags)
        bag_tables.append(table)
        event_tables.append(pq.read_table(events))
        for key in zip(table.column('bag').to_pylist(), table.column('params').to_pylist(),
                       strict=True):
            chosen[key] = index
    kept_bags: list[pa.Table] = []
    kept_events: list[pa.Table] = []
    for index, (table, events) in enumerate(zip(bag_tables, event_tables, strict=True)):
        for source, target in ((table, kept_bags), (events, kept_events)):
            mask = [chosen[key] == index for key in zip(
                source.column('bag').to_pylist(), source.column('params').to_pylist(),
                strict=True)]
            target.append(source.filter(pa.array(mask, type=pa.bool_())))
    merged_bags = _sorted(_concat(kept_bags, schema), ('bag', 'params'))
    merged_events = _sorted(_concat(kept_events, EVENT_SCHEMA), ('bag', 'params', 'event'))
    final = final_paths(out_dir)
    _write_parquet(merged_bags, final[f'{BAGS_STEM}.parquet'])
    _write_csv(merged_bags, final[f'{BAGS_STEM}.csv'])
    _write_parquet(merged_events, final[f'{EVENTS_STEM}.parquet'])
    _write_csv(merged_events, final[f'{EVENTS_STEM}.csv'])
    clear_parts(out_dir)
    with_parts = out_dir / PARTS_FOLDER
    if with_parts.is_dir() and not any(with_parts.iterdir()):
        with_parts.rmdir()
    return merged_bags, merged_events
