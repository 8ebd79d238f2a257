"""Errors of the configuration layer."""

from __future__ import annotations

from tract_estimator.core.errors import ParameterError


class ParameterFileError(ParameterError):
    """A parameter file that cannot be read, parsed, or holds invalid parameters."""
