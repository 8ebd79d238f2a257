"""Errors of the bag layer."""

from __future__ import annotations


class BagError(ValueError):
    """A bag that cannot be read or written.

    Missing, truncated or corrupt files, bags without the needed topics or with messages that do
    not decode, and message definitions missing from the installed interfaces. The message
    names the file (or type) and what is wrong with it.
    """


class OutputError(BagError):
    """An output file (bag, CSV, plot) that cannot be written, or that would overwrite an input.

    A subclass of :class:`BagError`, so that whatever reports bag problems reports these too.
    """
