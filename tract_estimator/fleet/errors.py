"""Errors of fleet runs."""

from __future__ import annotations


class FleetError(ValueError):
    """A fleet run that cannot start: a bad manifest, URL, option or output folder.

    Problems of single bags are not raised: they become the ``error`` cell of the bag's row.
    The message is one line naming the file or option and what is wrong with it.
    """


class FleetClusterError(RuntimeError):
    """The Dask cluster cannot be started, or the ``--scheduler`` cannot be reached."""
