"""tract fleet on a real LocalCluster: the tables equal tract replay, faults, resume, loopback."""

from __future__ import annotations

import csv
import json
import math
import os
import shlex
import signal
import threading
from pathlib import Path
from typing import Any

import psutil
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tests.fleet.bags import Fleet
from tests.replay.test_standard_inputs import (
    NATIVE_BAG,
    PARAMS,
    RENAMED,
    TORQUE_TOPIC,
    standard_params,
    write_renamed,
    write_standard,
)
from tract_estimator.cli.main import main as tract_main
from tract_estimator.fleet.overview import OVERVIEW_NAME
from tract_estimator.fleet.report import replay_command
from tract_estimator.fleet.run import FleetCluster, FleetResult, FleetSettings, run_fleet
from tract_estimator.fleet.sources import jobs_from_arguments, jobs_from_manifest
from tract_estimator.fleet.tables import BAG_COLUMNS, EVENT_COLUMNS, RESERVED_NAMES
from tract_estimator.messages.outputs import WHEEL_NAMES
from tract_estimator.replay.topic_matching import parse_remaps

RUN_COLUMNS = ('replay_s',)
"""Columns about the run, not the bag: they differ between runs."""


def _number(value: Any) -> Any:
    """A --json number: non-finite floats are printed as strings."""
    return float(value) if isinstance(value, str) else value


def expected_row(document: dict[str, Any], bag: str, params: str) -> dict[str, Any]:
    """The bag-table cells that ``tract replay --json`` output gives for one bag."""
    identifications = document['friction_identifications']
    lowest = min(identifications, key=lambda item: item['friction_coefficient'], default=None)
    kinds = [event['kind'] for event in document['events']]
    row: dict[str, Any] = {
        'bag': bag, 'params': params, 'error': '', 'bag_path': document['bag'],
        'namespace': document['namespace'], 'duration_s': document['duration_s'],
        'copied_messages': document['copied_messages'], 'outputs': document['outputs'],
        'min_margin': _number(document['min_margin']),
        'min_margin_time_s': document['min_margin_time_s'],
        'over_limit_s': document['time_over_limit_s'],
        'cap_active_s': document['cap_active_s'],
        'slip_threshold': document['slip_threshold'],
        'peak_slip': _number(document['peak_slip']),
        'peak_slip_time_s': document['peak_slip_time_s'],
        'slip_above_threshold_s': document['slip_above_threshold_s'],
        'min_friction_coefficient': document['min_friction_coefficient'],
        'friction_identification_count': len(identifications),
        'friction_identified_min': None if lowest is None else lowest['friction_coefficient'],
        'friction_identified_min_time_s': None if lowest is None else lowest['time_s'],
        'friction_identifications': json.dumps(identifications),
        'over_limit_events': kinds.count('over_limit'),
        'wheelspin_events': kinds.count('wheelspin'),
        'friction_drop_events': kinds.count('friction_drop'),
        'truth_compared': document['truth_compared'],
        'load_rms_pct_max': max((error['rms_pct'] for error in document['load_errors']),
                                default=None),
    }
    for name, count in document['input_messages'].items():
        row[f'{name}_messages'] = count
    for name, count in document['status_counts'].items():
        row[f'{name}_outputs'] = count
    for wheel in WHEEL_NAMES:
        error = next((item for item in document['load_errors'] if item['wheel'] == wheel), None)
        for figure in ('rms_n', 'rms_pct', 'max_n', 'max_pct'):
            row[f'load_{figure}_{wheel}'] = None if error is None else error[figure]
    return row


def tract_replay(capsys: pytest.CaptureFixture[str], out: Path, bag: str,
                 params: str) -> tuple[int, dict[str, Any] | None, str]:
    """``tract replay BAG --params FILE --out OUT --json``: exit code, document, stderr."""
    capsys.readouterr()
    code = tract_main(['replay', bag, '--params', params, '--out', str(out), '--json'])
    printed = capsys.readouterr()
    return code, (json.loads(printed.out) if code == 0 else None), printed.err.strip()


def _same(have: Any, want: Any) -> bool:
    if isinstance(have, float) and isinstance(want, float) and math.isnan(have):
        return math.isnan(want)
    return bool(have == want)


def _bag_rows(result: FleetResult) -> dict[tuple[str, str], dict[str, Any]]:
    return {(row['bag'], row['params']): row for row in result.bags.to_pylist()}


def _without_run_columns(table: pa.Table) -> list[dict[str, Any]]:
    return [{name: value for name, value in row.items() if name not in RUN_COLUMNS}
            for row in table.to_pylist()]


@pytest.fixture(scope='module')
def full_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder of the whole manifest's tables."""
    return tmp_path_factory.mktemp('full')


@pytest.fixture(scope='module')
def full_run(fleet: Fleet, cluster: FleetCluster, full_out: Path) -> FleetResult:
    """The whole manifest, once, on the shared cluster."""
    return run_fleet(jobs_from_manifest(str(fleet.manifest), reserved=RESERVED_NAMES),
                     FleetSettings(out_dir=full_out), client=cluster.client)


def test_tables_equal_tract_replay_bag_by_bag(fleet: Fleet, full_run: FleetResult,
                                              capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path) -> None:
    """Every column of every bag row and every event row is what tract replay --json says."""
    rows = _bag_rows(full_run)
    assert {bag for bag, _ in rows} == {*fleet.good, *fleet.bad}
    events = full_run.events.to_pylist()
    for (bag, params), row in rows.items():
        code, document, stderr = tract_replay(capsys, tmp_path / 'one.mcap', row['bag_path'],
                                              row['params_path'])
        assert row['bag_path'] == str(fleet.root / bag)
        assert row['params_path'] == str(fleet.root / params)
        assert row['vehicle'] == ('' if bag in fleet.bad else row['vehicle'])
        if bag in fleet.bad:
            assert code == 2 and document is None
            assert row['error'] == stderr.removeprefix('tract replay: ') != ''
            assert all(row[column.name] is None for column in BAG_COLUMNS
                       if column.json_key and column.name not in ('bag_path',))
            assert not [event for event in events if event['bag'] == bag]
            continue
        assert code == 0 and document is not None, stderr
        for name, want in expected_row(document, bag, params).items():
            assert _same(row[name], want), (bag, name, row[name], want)
        mine = [event for event in events if event['bag'] == bag]
        assert [event['event'] for event in mine] == list(range(len(document['events'])))
        for event, want in zip(mine, document['events'], strict=True):
            assert {name: event[name] for name in want} == want, bag
    assert {row['tags'] for row in rows.values()} == {'sim', 'synthetic', 'synthetic;long',
                                                      'bad'}
    assert sum(row['over_limit_events'] or 0 for row in rows.values()) > 0
    assert sum(row['wheelspin_events'] or 0 for row in rows.values()) > 0


def test_csv_tables_hold_the_parquet_cells(full_run: FleetResult, full_out: Path) -> None:
    """bags.csv and events.csv: the same cells, floats exact, nulls empty; columns as listed."""
    result, folder = full_run, full_out
    assert not (folder / 'parts').exists()
    for stem, table in (('bags', result.bags), ('events', result.events)):
        parquet = pq.read_table(folder / f'{stem}.parquet')
        assert parquet.equals(table)
        with (folder / f'{stem}.csv').open(newline='', encoding='utf-8') as stream:
            lines = list(csv.reader(stream))
        assert lines[0] == table.column_names
        for line, row in zip(lines[1:], table.to_pylist(), strict=True):
            for cell, value in zip(line, row.values(), strict=True):
                if value is None:
                    assert cell == ''
                elif isinstance(value, float):
                    assert _same(float(cell), value)
                else:
                    assert cell == str(value)
    names = [column.name for column in BAG_COLUMNS]
    assert result.bags.column_names == [*names[:3], 'tags', *names[3:]]
    assert result.events.column_names == [column.name for column in EVENT_COLUMNS]
    assert (folder / OVERVIEW_NAME).exists() is False  # the library writes no overview


def _rerun(fleet: Fleet, cluster: FleetCluster, out: Path, **options: Any) -> FleetResult:
    return run_fleet(jobs_from_manifest(str(fleet.manifest), reserved=RESERVED_NAMES),
                     FleetSettings(out_dir=out, **options.pop('settings', {})),
                     client=cluster.client, **options)


def test_a_worker_killed_mid_task_is_retried(fleet: Fleet, cluster: FleetCluster,
                                             full_run: FleetResult, tmp_path: Path) -> None:
    """SIGKILL to the worker running the longest bag: the tables still come out the same."""
    client = cluster.client
    killed: list[int] = []

    def kill_the_long_bag() -> None:
        # The longest bag is submitted first, as task tract-replay-0.
        for _ in range(6000):
            processing = client.processing()
            worker = next((address for address, keys in processing.items()
                           if 'tract-replay-0' in keys), None)
            if worker is not None:
                pid = client.run(os.getpid, workers=[worker])[worker]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            threading.Event().wait(0.01)

    killer = threading.Thread(target=kill_the_long_bag)
    killer.start()
    result = _rerun(fleet, cluster, tmp_path)
    killer.join()
    assert killed, 'the long bag was never seen processing'
    assert killed[0] not in client.run(os.getpid).values()
    assert _without_run_columns(result.bags) == _without_run_columns(full_run.bags)
    assert result.events.equals(full_run.events)


def test_resume_skips_what_is_done_and_retries_errors(fleet: Fleet, cluster: FleetCluster,
                                                      full_run: FleetResult,
                                                      tmp_path: Path) -> None:
    """A run stopped after a few bags, resumed: only the rest runs; the tables are complete."""
    finished: list[float] = []
    first = _rerun(fleet, cluster, tmp_path, progress=finished.append,
                   should_stop=lambda: len(finished) >= 8)
    assert first.interrupted and 0 < len(first.bags) < len(full_run.bags)
    done = {(row['bag'], row['params']) for row in first.bags.to_pylist() if not row['error']}
    second = _rerun(fleet, cluster, tmp_path, settings={'resume': True})
    assert not second.interrupted
    assert second.skipped == len(done)
    assert second.finished == len(full_run.bags) - len(done)
    assert _without_run_columns(second.bags) == _without_run_columns(full_run.bags)
    assert second.events.equals(full_run.events)
    third = _rerun(fleet, cluster, tmp_path, settings={'resume': True})
    assert third.skipped == len(fleet.good) and third.finished == len(fleet.bad)


def test_cluster_listens_on_loopback_only(cluster: FleetCluster) -> None:
    """Scheduler, nannies and workers: every listening socket is on 127.0.0.1."""
    pids = {os.getpid(), *cluster.client.run(os.getpid).values()}
    listening = [connection.laddr for pid in pids
                 for connection in psutil.Process(pid).net_connections(kind='inet')
                 if connection.status == psutil.CONN_LISTEN]
    assert listening
    assert {address.ip for address in listening} == {'127.0.0.1'}


def test_worst_bag_command_reproduces_its_row(full_run: FleetResult, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """The overview's command for a bag, run as it is, gives that bag's minimum margin."""
    row = min((row for row in full_run.bags.to_pylist() if row['min_margin'] is not None),
              key=lambda row: row['min_margin'])
    words = shlex.split(replay_command(row, FleetSettings(out_dir=tmp_path)))
    assert words[:2] == ['tract', 'replay']
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert tract_main([*words[1:], '--json']) == 0
    assert json.loads(capsys.readouterr().out)['min_margin'] == row['min_margin']
    assert (tmp_path / words[words.index('--plot') + 1]).is_file()


def test_remapped_and_standard_type_bags_replay_as_tract_replay(
        cluster: FleetCluster, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--remap and inputs.* reach the workers: each row is tract replay's with the same."""
    renamed = write_renamed(tmp_path / 'renamed')
    standard = write_standard(tmp_path / 'standard')
    standard_yaml = standard_params(tmp_path / 'standard.yaml')
    remap_texts = [f'{new}:={old.lstrip("/")}' for old, new in RENAMED.items()]
    native_code, native, _ = tract_replay(capsys, tmp_path / 'native.mcap', str(NATIVE_BAG),
                                          str(PARAMS))
    assert native_code == 0 and native is not None
    standard_remaps = [f'{TORQUE_TOPIC}:=/vehicle/engine/torque_actual']
    for bag, params, remaps in ((renamed, PARAMS, remap_texts),
                                (standard, standard_yaml, standard_remaps)):
        settings = FleetSettings(out_dir=tmp_path / f'out_{bag.name}',
                                 remaps=parse_remaps(remaps))
        result = run_fleet(jobs_from_arguments([str(bag)], str(params)), settings,
                           client=cluster.client)
        [row] = result.bags.to_pylist()
        capsys.readouterr()
        code = tract_main(['replay', str(bag), '--params', str(params), '--out',
                           str(tmp_path / f'{bag.name}.mcap'), '--json',
                           *(word for text in remaps for word in ('--remap', text))])
        printed = capsys.readouterr()
        assert code == 0, printed.err
        document = json.loads(printed.out)
        for name, want in expected_row(document, str(bag), str(params)).items():
            assert _same(row[name], want), (bag.name, name, row[name], want)
        # The inputs were found and converted: the native bag's replay, outputs for outputs.
        assert row['outputs'] == native['outputs']
        assert document['status_counts'] == native['status_counts']
        assert document['min_margin'] == pytest.approx(native['min_margin'], rel=1e-9)
        command = replay_command(row, settings)
        assert all(f'--remap {rule.source}:={rule.target}' in command
                   for rule in settings.remaps), command
        assert len(settings.remaps) == len(remaps)
