"""Fixtures of the fleet tests: one real LocalCluster with worker processes, a folder of bags."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.fleet.bags import Fleet, make_fleet
from tract_estimator.fleet.run import FleetCluster, FleetSettings


@pytest.fixture(scope='session')
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Fleet:
    """About twenty bags (five of them bad) with a manifest, made once."""
    return make_fleet(tmp_path_factory.mktemp('fleet'))


@pytest.fixture(scope='session')
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[FleetCluster]:
    """The embedded cluster tract fleet starts: two worker processes on 127.0.0.1."""
    started = FleetCluster(FleetSettings(out_dir=tmp_path_factory.mktemp('unused'), workers=2))
    yield started
    started.close()
