"""Errors of the CAN layer."""

from __future__ import annotations


class CanInputError(ValueError):
    """CAN data that cannot be turned into the estimator's inputs.

    Every message is one line naming the file (and, for a map, the key) and what is allowed.
    """


class CanMapError(CanInputError):
    """A signal map or a DBC that cannot be used: unreadable, or the two do not agree."""


class CanLogError(CanInputError):
    """A CAN log that cannot be read at all (missing, an unknown format, no frame in it)."""
