"""The one table every benchmark contributes rows to: figure, baseline, ratio, target, result.

Benchmarks that repeat a measurement give the median in ``measured``, ``baseline`` and
``ratio`` (the median of the per-repeat ratios) and the range of those ratios in ``spread``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

COLUMNS = ('benchmark', 'measured', 'baseline', 'ratio', 'spread', 'target', 'result')


@dataclass(frozen=True, slots=True)
class Row:
    """One figure of the table.

    Attributes:
        name: What is measured, with its unit.
        measured: The figure, formatted.
        baseline: The baseline figure of the same run, formatted, with what it is.
        ratio: measured / baseline (or as the row states), NaN when it has none.
        target: The target in words ('' when the row only informs).
        passed: Whether the target is met; None when the row has no target.
        spread: The range of the ratio over repeats, formatted ('' for one measurement).
    """

    name: str
    measured: str
    baseline: str
    ratio: float
    target: str = ''
    passed: bool | None = None
    spread: str = ''

    def cells(self) -> tuple[str, ...]:
        """The row as table cells."""
        ratio = '' if math.isnan(self.ratio) else f'{self.ratio:.3g}x'
        result = {None: '', True: 'PASS', False: 'MISS'}[self.passed]
        return (self.name, self.measured, self.baseline, ratio, self.spread, self.target,
                result)


def checked(name: str, measured: str, baseline: str, ratio: float, *, target: str,
            test: Callable[[float], bool], spread: str = '') -> Row:
    """A row whose ratio is judged by ``test`` (PASS or MISS)."""
    return Row(name, measured, baseline, ratio, target, bool(test(ratio)), spread)


def format_table(rows: Sequence[Row]) -> str:
    """A Markdown table of ``rows`` with aligned columns."""
    cells = [COLUMNS, *(row.cells() for row in rows)]
    widths = [max(len(line[column]) for line in cells) for column in range(len(COLUMNS))]

    def line(values: Sequence[str]) -> str:
        return '| ' + ' | '.join(value.ljust(width)
                                 for value, width in zip(values, widths, strict=True)) + ' |'

    return '\n'.join([line(COLUMNS), line(['-' * width for width in widths]),
                      *(line(values) for values in cells[1:])])
