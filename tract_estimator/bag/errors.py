"""Errors of the bag layer."""

from __future__ import annotations


class BagError(ValueError):
    """A bag that cannot be read or written.

    Missing, truncated or corrupt files, bags without the needed topics or with messages that do
    not decode, and message definitions missing from the installed interfaces. The message
    names the file (or type) and what is wrong with it.
    """
