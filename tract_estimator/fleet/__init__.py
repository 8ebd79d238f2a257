"""Fleet-scale replay: many bags through the estimator on Dask workers, into tables.

:func:`run_fleet` runs the jobs that :mod:`~tract_estimator.fleet.sources` makes from paths,
globs, folders and manifests; each task replays one bag (:mod:`~tract_estimator.fleet.task`);
the rows go into the bag and event tables (:mod:`~tract_estimator.fleet.tables`). ``tract
fleet`` is the command line; ``docs/fleet.md`` describes it.

The names below are loaded on first use: importing :mod:`tract_estimator.fleet.errors` (as the
exit-code table of every ``tract`` command does) must not load pyarrow and the replay.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tract_estimator.fleet.errors import FleetClusterError, FleetError
    from tract_estimator.fleet.run import FleetResult, FleetSettings, run_fleet
    from tract_estimator.fleet.sources import BagJob, jobs_from_arguments, jobs_from_manifest
    from tract_estimator.fleet.tables import BAG_COLUMNS, EVENT_COLUMNS

__all__ = [
    'BAG_COLUMNS',
    'EVENT_COLUMNS',
    'BagJob',
    'FleetClusterError',
    'FleetError',
    'FleetResult',
    'FleetSettings',
    'jobs_from_arguments',
    'jobs_from_manifest',
    'run_fleet',
]

_MODULES = {
    'BAG_COLUMNS': 'tables', 'EVENT_COLUMNS': 'tables', 'BagJob': 'sources',
    'FleetClusterError': 'errors', 'FleetError': 'errors', 'FleetResult': 'run',
    'FleetSettings': 'run', 'jobs_from_arguments': 'sources', 'jobs_from_manifest': 'sources',
    'run_fleet': 'run',
}


def __getattr__(name: str) -> Any:
    """Load an exported name from its module on first use."""
    module = _MODULES.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'{__name__}.{module}'), name)
