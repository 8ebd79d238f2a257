"""Errors of the physics core."""

from __future__ import annotations


class ParameterError(ValueError):
    """Vehicle, drivetrain or road parameters that are missing, mistyped or non-physical.

    ``problems`` holds one line per problem, each naming the dotted parameter, its value and
    the allowed range; the message joins them so that one error reports everything at once.
    """

    def __init__(self, problems: list[str], *, source: str | None = None) -> None:
        """Build the error from its problem lines; ``source`` names the file they came from."""
        self.problems = list(problems)
        self.source = source
        where = f' in {source}' if source else ''
        count = len(self.problems)
        header = f'{count} invalid parameter{"s" if count != 1 else ""}{where}:'
        super().__init__('\n  '.join([header, *self.problems]))


class OperatingPointError(ValueError):
    """An operating point the core cannot evaluate, e.g. a gear the drivetrain does not have."""
