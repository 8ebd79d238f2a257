"""Errors of the closed-loop prototyping tools."""

from __future__ import annotations

from tract_estimator.player.errors import LiveRunError

__all__ = ['ControllerLoadError', 'ControllerSettingsError', 'LiveLoopError', 'PrototypeError']


class PrototypeError(RuntimeError):
    """A closed-loop run that cannot start or cannot go on; the message says why."""


class ControllerLoadError(PrototypeError, ValueError):
    """A controller name or ``module.path:ClassName`` that does not give a usable controller."""


class ControllerSettingsError(PrototypeError, ValueError):
    """``controller.*`` parameters that are mistyped or out of range.

    ``problems`` holds one line per problem, each naming the parameter, its value and the
    allowed range.
    """

    def __init__(self, problems: list[str], *, source: str | None = None) -> None:
        """Build the error from its problem lines; ``source`` names the file they came from."""
        self.problems = list(problems)
        where = f' in {source}' if source else ''
        count = len(self.problems)
        header = f'{count} invalid controller parameter{"s" if count != 1 else ""}{where}:'
        super().__init__('\n  '.join([header, *self.problems]))


LiveLoopError = LiveRunError
"""The error of a ``--live`` run whose node did not start, answer in time, or kept running:
:class:`~tract_estimator.player.errors.LiveRunError`, the one error of both live players (this
name is kept for existing callers; it is no PrototypeError)."""
