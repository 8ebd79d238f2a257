"""Errors of the I/O layer."""

from __future__ import annotations

from tract_estimator.core.errors import ParameterError


class ParameterFileError(ParameterError):
    """A parameter file that cannot be read, parsed, or holds invalid parameters."""


class BagError(ValueError):
    """A bag that cannot be read or written.

    Missing, truncated or corrupt files, bags without the needed topics or with messages that do
    not decode, and message definitions missing from the installed interfaces. The message
    names the file (or type) and what is wrong with it.
    """

