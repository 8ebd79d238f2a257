"""A one-line progress bar for long commands, shown only when standard output is a terminal."""

from __future__ import annotations

import sys
from typing import TextIO

_WIDTH = 30


class ProgressBar:
    """Draws ``label [#####.....]  42 %`` in place on a TTY; does nothing elsewhere.

    Args:
        label: Text before the bar.
        stream: Where to draw; standard output when None.
    """

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        """Prepare the bar; nothing is drawn until the first update."""
        self.label = label
        self.stream = stream if stream is not None else sys.stdout
        self.enabled = self.stream.isatty()
        self._shown = -1

    def __call__(self, fraction: float) -> None:
        """Show ``fraction`` (0..1) done; redraws only when the whole percent changes."""
        if not self.enabled:
            return
        percent = max(0, min(100, int(fraction * 100)))
        if percent == self._shown:
            return
        self._shown = percent
        filled = percent * _WIDTH // 100
        bar = '#' * filled + '.' * (_WIDTH - filled)
        self.stream.write(f'\r{self.label} [{bar}] {percent:3d} %')
        self.stream.flush()

    def close(self) -> None:
        """End the line, if anything was drawn."""
        if self.enabled and self._shown >= 0:
            self.stream.write('\n')
            self.stream.flush()
