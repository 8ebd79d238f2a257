"""Which bags a fleet run takes: paths, globs, folders, manifests, URLs; and the part files."""

from __future__ import annotations

from pathlib import Path

import fsspec
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tract_estimator.fleet.errors import FleetError
from tract_estimator.fleet.sources import (
    BagJob,
    jobs_from_arguments,
    jobs_from_manifest,
    output_names,
)
from tract_estimator.fleet.storage import is_url, local_copy
from tract_estimator.fleet.tables import (
    RESERVED_NAMES,
    PartWriter,
    bag_schema,
    merge,
    replayed_keys,
)
from tract_estimator.fleet.task import BagOutcome


def _tree(root: Path) -> None:
    for name in ('a.mcap', 'b/c.mcap', 'b/d/e.mcap', 'b/notes.txt', 'ros/metadata.yaml',
                 'ros/ros_0.mcap', 'empty/.keep'):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_bytes(b'')


def test_folders_globs_and_rosbag2_folders(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                           ) -> None:
    """A folder is searched in name order; a rosbag2 folder is one bag; globs expand."""
    _tree(tmp_path)
    monkeypatch.chdir(tmp_path)
    jobs = jobs_from_arguments(['.', 'b/*.mcap', 'ros', 'missing.mcap', 'x*', 'empty'],
                               'p.yaml')
    assert [(job.bag, job.error.split(':', 1)[-1].strip()) for job in jobs] == [
        ('a.mcap', ''), ('b/c.mcap', ''), ('b/d/e.mcap', ''), ('ros', ''), ('missing.mcap', ''),
        ('x*', 'the pattern matches no file'),
        ('empty', 'no bags in this folder (no *.mcap files, no rosbag2 folders)')]
    assert [job.bag for job in jobs_from_arguments(['b/**/*.mcap', 'b/c.mcap'], 'p')] == [
        'b/c.mcap', 'b/d/e.mcap']


def test_file_urls_expand_through_fsspec(tmp_path: Path) -> None:
    """file:// URLs: globs and folders listed by fsspec, bags read in place."""
    _tree(tmp_path)
    jobs = jobs_from_arguments([f'file://{tmp_path}/b', f'file://{tmp_path}/*.mcap'], 'p')
    assert [job.bag for job in jobs] == [f'file://{tmp_path}/b/c.mcap',
                                         f'file://{tmp_path}/b/d/e.mcap',
                                         f'file://{tmp_path}/a.mcap']
    assert is_url(jobs[0].bag) and not is_url(str(tmp_path))
    with local_copy(jobs[0].bag) as local:
        assert local == tmp_path / 'b' / 'c.mcap'


def test_remote_bags_are_copied_and_removed() -> None:
    """A bag on another file system is read from a temporary copy, removed afterwards."""
    with fsspec.open('memory://fleet/one.mcap', 'wb') as stream:
        stream.write(b'bytes of a bag')
    with local_copy('memory://fleet/one.mcap') as local:
        assert local.read_bytes() == b'bytes of a bag'
    assert not local.exists()
    with pytest.raises(FileNotFoundError), local_copy('memory://fleet/none.mcap'):
        pass
    with pytest.raises(FleetError, match='cannot open this URL'):
        jobs_from_arguments(['nosuchprotocol://x/y.mcap'], 'p')


def test_manifest_paths_from_its_folder(tmp_path: Path) -> None:
    """CSV and YAML manifests: relative cells from the manifest's folder, more columns kept."""
    (tmp_path / 'm.csv').write_text(
        'bag,params,vehicle,tags\nruns/a.mcap,p.yaml,car1,wet\n/abs/b.mcap,file:///p.yaml,,\n'
        'runs/a.mcap,p.yaml,car1,again\n', encoding='utf-8')
    jobs = jobs_from_manifest(str(tmp_path / 'm.csv'), reserved=RESERVED_NAMES)
    assert jobs == [
        BagJob(bag='runs/a.mcap', params='p.yaml', bag_path=str(tmp_path / 'runs' / 'a.mcap'),
               params_path=str(tmp_path / 'p.yaml'), vehicle='car1', extra=(('tags', 'wet'),)),
        BagJob(bag='/abs/b.mcap', params='file:///p.yaml', bag_path='/abs/b.mcap',
               params_path='file:///p.yaml', extra=(('tags', ''),))]
    (tmp_path / 'm.yaml').write_text('bags:\n  - {bag: a.mcap, params: p.yaml, route: 7}\n',
                                     encoding='utf-8')
    assert jobs_from_manifest(str(tmp_path / 'm.yaml'))[0].extra == (('route', '7'),)


@pytest.mark.parametrize(('text', 'message'), [
    ('bag,vehicle\na.mcap,x\n', 'no column params'),
    ('bag,params\na.mcap,\n', 'row 1: the params cell is empty'),
    ('bag,params,min_margin\na.mcap,p,1\n', "column 'min_margin' is a column of the tables"),
    ('bag,params\na.mcap,p,extra\n', 'more cells than the 2 columns'),
])
def test_manifest_problems_are_named(tmp_path: Path, text: str, message: str) -> None:
    """A manifest that cannot be used: one error naming the file and what is wrong."""
    (tmp_path / 'm.csv').write_text(text, encoding='utf-8')
    with pytest.raises(FleetError, match=message):
        jobs_from_manifest(str(tmp_path / 'm.csv'), reserved=RESERVED_NAMES)


def test_output_names_are_distinct() -> None:
    """Mirrored paths; one bag with two parameter files, '..' and URLs get distinct names."""
    jobs = [BagJob(bag=bag, params=params, bag_path=bag, params_path=params)
            for bag, params in (('runs/a.mcap', 'dry.yaml'), ('runs/a.mcap', 'wet.yaml'),
                                ('../x/ros', 'p.yaml'), ('s3://bucket/runs/a.mcap', 'p.yaml'),
                                ('/abs/runs/a.mcap', 'p.yaml'))]
    assert list(output_names(jobs).values()) == [
        'runs/a.mcap', 'runs/a--wet.mcap', '__/x/ros.mcap', 'bucket/runs/a.mcap',
        'abs/runs/a.mcap']


def _outcome(bag: str, error: str = '') -> BagOutcome:
    return BagOutcome(job=BagJob(bag=bag, params='p', bag_path=bag, params_path='p'),
                      summary=None, error=error, replay_s=0.0)


def test_parts_merge_latest_row_wins(tmp_path: Path) -> None:
    """A later row replaces an earlier one; a lone bags part is ignored; errors are not done."""
    schema = bag_schema()
    first = PartWriter(tmp_path, schema)
    first.add(_outcome('a', error='a: broken'))
    first.add(_outcome('b'))
    first.flush()
    second = PartWriter(tmp_path, schema)
    second.add(_outcome('a'))
    second.flush()
    lone = tmp_path / 'parts' / 'bags-99999999999999999999-1-000001.parquet'
    pq.write_table(pa.Table.from_pylist([{'bag': 'c', 'params': 'p', 'error': ''}],
                                        schema=schema), lone)
    assert replayed_keys(tmp_path) == {('a', 'p'), ('b', 'p')}
    bags, events = merge(tmp_path, schema, include_final=False)
    assert [(row['bag'], row['error']) for row in bags.to_pylist()] == [('a', ''), ('b', '')]
    assert events.num_rows == 0
    assert not (tmp_path / 'parts').exists()
    assert replayed_keys(tmp_path) == {('a', 'p'), ('b', 'p')}


def test_docs_list_every_column() -> None:
    """docs/fleet.md names every column of both tables, with its unit column."""
    from tract_estimator.fleet.tables import BAG_COLUMNS, EVENT_COLUMNS

    text = (Path(__file__).resolve().parents[2] / 'docs' / 'fleet.md').read_text(
        encoding='utf-8')
    for column in (*BAG_COLUMNS, *EVENT_COLUMNS):
        assert f'`{column.name}`' in text, column.name
