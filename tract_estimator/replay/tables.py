"""What a replay read and produced, as one table per topic: the rows behind CSV files and plots.

Every table has ``log_time_ns`` (bag receive time) and ``stamp_ns`` (header stamp) first, then
its data columns; a CSV adds ``time_s``, the stamp in seconds since the first input's stamp.
The columns of the output topics, and of truth topics of the same message types, come from
:data:`tract_estimator.messages.outputs.OUTPUTS`. The summary is not computed from these
tables (:class:`~tract_estimator.replay.summary.SummaryAccumulator` keeps it as running totals);
the tables are kept only when CSV files or a plot are asked for.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from tract_estimator.bag.output import OutputSet, atomic_output
from tract_estimator.messages.outputs import OUTPUTS, WHEEL_NAMES, message_columns
from tract_estimator.messages.topics import TRUTH_TOPICS
from tract_estimator.runtime import InputName, InputRejection

if TYPE_CHECKING:
    from collections.abc import Iterable

    from tract_estimator.messages.cdr import Value
    from tract_estimator.replay.conversions import InputMessage
    from tract_estimator.runtime import OutputRecord

_TIME_COLUMNS = ('log_time_ns', 'stamp_ns', 'time_s')

TABLE_COLUMNS: dict[str, tuple[str, ...]] = {
    InputName.ENGINE_TORQUE.value: ('torque_nm',),
    InputName.GEAR.value: ('gear',),
    InputName.WHEEL_SPEEDS.value: tuple(f'{wheel}_radps' for wheel in WHEEL_NAMES),
    **{output.topic: output.columns for output in OUTPUTS},
    **{relative: message_columns(type_name) for relative, type_name in TRUTH_TOPICS.items()},
}
"""Data columns of each table (after log_time_ns and stamp_ns), keyed by relative topic."""


def _plain(value: Value) -> float | int:
    """A table value: floats stay floats; bools and enums become ints."""
    return value if isinstance(value, float) else int(value)


@dataclass(slots=True)
class Table:
    """Rows of one topic: ``(log_time_ns, stamp_ns, *values)``."""

    columns: tuple[str, ...]
    rows: list[tuple[float, ...]] = field(default_factory=list)

    def column(self, name: str) -> list[float]:
        """One data column's values."""
        index = self.columns.index(name) + 2
        return [row[index] for row in self.rows]

    def append(self, log_time_ns: int, stamp_ns: int, values: Iterable[Value]) -> None:
        """Add one row."""
        self.rows.append((log_time_ns, stamp_ns, *(_plain(value) for value in values)))


DIAGNOSTICS_COLUMNS = ('log_time_ns', 'stamp_ns', 'time_s', 'name', 'hardware_id', 'level',
                       'level_name', 'message', 'values')
"""Columns of ``diagnostics.csv``: one row per status of each ``/diagnostics`` message."""
DIAGNOSTIC_LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
"""``diagnostic_msgs/DiagnosticStatus`` levels by value."""


@dataclass(frozen=True, slots=True)
class DiagnosticRow:
    """One status of a ``/diagnostics`` message a live replay recorded.

    Attributes:
        log_time_ns: When it was recorded (the sim time at receipt) [ns].
        stamp_ns: The message's header stamp [ns].
        name: The status's name.
        hardware_id: Its hardware id.
        level: 0 OK, 1 WARN, 2 ERROR, 3 STALE.
        message: Its message.
        values: Its key-value pairs, in order.
    """

    log_time_ns: int
    stamp_ns: int
    name: str
    hardware_id: str
    level: int
    message: str
    values: tuple[tuple[str, str], ...]


class ReplayLog:
    """Collects the inputs, outputs and truth of one replay, one :class:`Table` per topic.

    A live replay also adds the node's ``/diagnostics``, one :class:`DiagnosticRow` per status.
    """

    def __init__(self) -> None:
        """Start with empty tables."""
        self.tables = {name: Table(columns) for name, columns in TABLE_COLUMNS.items()}
        self.diagnostics: list[DiagnosticRow] = []
        self.first_stamp_ns: int | None = None

    def add_input(self, message: InputMessage) -> None:
        """Record an input message; one that gave no sample (a rejection) has no row."""
        sample = message.sample
        if self.first_stamp_ns is None:
            self.first_stamp_ns = sample.stamp_ns
        if not isinstance(sample, InputRejection):
            self.tables[message.name.value].append(message.log_time_ns, sample.stamp_ns,
                                                   sample.values)

    def add_output(self, log_time_ns: int, record: OutputRecord) -> None:
        """Record the outputs of one wheel-speed sample, logged at ``log_time_ns``."""
        for output in OUTPUTS:
            self.tables[output.topic].append(
                log_time_ns, record.stamp_ns,
                (*(getattr(record, name) for name in output.record_columns),
                 *output.values(record)))

    def add_truth(self, relative: str, log_time_ns: int, stamp_ns: int,
                  values: Iterable[Value]) -> None:
        """Record a truth message's flat field values (``truth/wheel_loads``, ...)."""
        self.tables[relative].append(log_time_ns, stamp_ns, values)

    def add_diagnostic(self, row: DiagnosticRow) -> None:
        """Record one status of a ``/diagnostics`` message."""
        self.diagnostics.append(row)

    def time_s(self, stamp_ns: float) -> float:
        """Seconds since the first input stamp."""
        return (stamp_ns - (self.first_stamp_ns or 0)) * 1e-9

    def write_csv(self, directory: str | Path, *,
                  output_set: OutputSet | None = None) -> list[Path]:
        """One CSV per non-empty table in ``directory`` (created); return the files written.

        Files are named after the topic (``truth/wheel_loads`` -> ``truth_wheel_loads.csv``);
        the header row names each column with its unit. Recorded diagnostics go into
        ``diagnostics.csv`` (:data:`DIAGNOSTICS_COLUMNS`; ``values`` as ``key=value`` pairs
        joined by ``; ``). Each appears only when complete
        (:func:`~tract_estimator.bag.output.atomic_output`); with ``output_set``, when that set
        is committed.
        """
        target = Path(directory)
        target.mkdir(parents=True, exist_ok=True)
        written = []
        for name, table in self.tables.items():
            if not table.rows:
                continue
            path = target / f'{name.replace("/", "_")}.csv'
            with (atomic_output(path, output_set=output_set) as temp,
                  temp.open('w', newline='', encoding='utf-8') as stream):
                writer = csv.writer(stream)
                writer.writerow((*_TIME_COLUMNS, *table.columns))
                for row in table.rows:
                    writer.writerow((row[0], row[1], f'{self.time_s(row[1]):.6f}',
                                     *(repr(value) if isinstance(value, float) else value
                                       for value in row[2:])))
            written.append(path)
        if self.diagnostics:
            path = target / 'diagnostics.csv'
            with (atomic_output(path, output_set=output_set) as temp,
                  temp.open('w', newline='', encoding='utf-8') as stream):
                writer = csv.writer(stream)
                writer.writerow(DIAGNOSTICS_COLUMNS)
                for item in self.diagnostics:
                    writer.writerow((
                        item.log_time_ns, item.stamp_ns, f'{self.time_s(item.stamp_ns):.6f}',
                        item.name, item.hardware_id, item.level,
                        DIAGNOSTIC_LEVELS.get(item.level, str(item.level)), item.message,
                        '; '.join(f'{key}={value}' for key, value in item.values)))
            written.append(path)
        return written
