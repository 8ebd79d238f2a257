"""Fleet-scale replay: many bags through the estimator on Dask workers, into tables.

:func:`run_fleet` runs the jobs that :mod:`~tract_estimator.fleet.sources` makes from paths,
globs, folders and manifests; each task replays one bag (:mod:`~tract_estimator.fleet.task`);
the rows go into the bag and event tables (:mod:`~tract_estimator.fleet.tables`). ``tract
fleet`` is the command line; ``docs/fleet.md`` describes it.
"""

from __future__ import annotations

from tract_estimator.fleet.errors import FleetError
from tract_estimator.fleet.run import FleetResult, FleetSettings, run_fleet
from tract_estimator.fleet.sources import BagJob, jobs_from_arguments, jobs_from_manifest
from tract_estimator.fleet.tables import BAG_COLUMNS, EVENT_COLUMNS

__all__ = [
    'BAG_COLUMNS',
    'EVENT_COLUMNS',
    'BagJob',
    'FleetError',
    'FleetResult',
    'FleetSettings',
    'jobs_from_arguments',
    'jobs_from_manifest',
    'run_fleet',
]
