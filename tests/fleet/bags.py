"""Small bags for the fleet tests: committed scenarios cut short, synthetic drives, bad files."""

from __future__ import annotations

import csv
import shutil
from dataclasses import dataclass
from pathlib import Path

from bench.synthetic import write_bag
from tract_estimator.bag.mcap_bag import BagReader, BagWriter, OfferedQos
from tract_estimator.replay.golden import read_expectation
from tract_estimator.sim.scenarios import SCENARIOS

REPO = Path(__file__).resolve().parents[2]
SCENARIO_SECONDS = 2.5
"""How much of each committed scenario bag a fleet test bag keeps."""
DRIVE_SECONDS = (3.0, 4.0, 5.0, 6.0)
LONG_SECONDS = 60.0
"""The longest bag: it is submitted first, and long enough to kill its worker mid-task."""
DRIVE_PARAMS = 'config/gillespie_rwd.yaml'


def trim_bag(source: Path, target: Path, seconds: float) -> Path:
    """The first ``seconds`` of log time of ``source``, every channel kept."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with BagReader(source) as reader, BagWriter(target) as writer:
        ids = {channel.key: writer.add_channel(channel) for channel in reader.channels}
        first = None
        for message in reader.messages():
            first = message.log_time_ns if first is None else first
            if message.log_time_ns - first > seconds * 1e9:
                break
            writer.write(ids[message.channel.key], message.log_time_ns, message.data,
                         publish_time_ns=message.publish_time_ns)
    return target


def foreign_bag(path: Path) -> Path:
    """A valid MCAP without the estimator's inputs: a std_msgs/String chatter topic."""
    with BagWriter(path) as writer:
        chatter = writer.add_topic('/chatter', 'std_msgs/msg/String', qos=OfferedQos.RELIABLE)
        for index in range(10):
            text = b'hi\x00'
            writer.write(chatter, 1_000_000_000 + index, b'\x00\x01\x00\x00'
                         + len(text).to_bytes(4, 'little') + text)
    return path


@dataclass(frozen=True, slots=True)
class Fleet:
    """A folder of bags with a manifest.

    Attributes:
        root: The folder.
        manifest: ``root/manifest.csv``: bag, params, vehicle, tags, relative to ``root``.
        good: Manifest bag cells that replay.
        bad: Manifest bag cells that do not (missing, corrupt, truncated, foreign, text).
        long: The longest bag's cell.
    """

    root: Path
    manifest: Path
    good: tuple[str, ...]
    bad: tuple[str, ...]
    long: str


def make_fleet(root: Path) -> Fleet:
    """About twenty bags under ``root``, a copy of their parameter files, and a manifest."""
    rows: list[dict[str, str]] = []
    (root / 'params').mkdir(parents=True)

    def params_cell(repo_path: str) -> str:
        target = root / 'params' / Path(repo_path).name
        if not target.exists():
            shutil.copyfile(REPO / repo_path, target)
        return f'params/{target.name}'

    for scenario in SCENARIOS:
        expected = read_expectation(REPO / 'bags' / f'{scenario.name}.expected.json')
        cell = f'scenarios/{scenario.name}.mcap'
        trim_bag(REPO / 'bags' / f'{scenario.name}.mcap', root / cell, SCENARIO_SECONDS)
        rows.append({'bag': cell, 'params': params_cell(expected['params']),
                     'vehicle': scenario.name.split('_')[0], 'tags': 'sim'})
    for seconds in DRIVE_SECONDS:
        cell = f'drives/drive_{seconds:g}s.mcap'
        (root / 'drives').mkdir(exist_ok=True)
        write_bag(root / cell, duration_s=seconds)
        rows.append({'bag': cell, 'params': params_cell(DRIVE_PARAMS), 'vehicle': 'rwd',
                     'tags': 'synthetic'})
    long = 'drives/long.mcap'
    write_bag(root / long, duration_s=LONG_SECONDS)
    rows.append({'bag': long, 'params': params_cell(DRIVE_PARAMS), 'vehicle': 'rwd',
                 'tags': 'synthetic;long'})
    good = tuple(row['bag'] for row in rows)
    (root / 'bad').mkdir()
    (root / 'bad' / 'corrupt.mcap').write_bytes(b'\x89MCAP0\r\n' + bytes(range(256)) * 4)
    whole = (root / 'scenarios' / 'rwd_dry_launch.mcap').read_bytes()
    (root / 'bad' / 'truncated.mcap').write_bytes(whole[:len(whole) // 2])
    foreign_bag(root / 'bad' / 'foreign.mcap')
    (root / 'bad' / 'notes.mcap').write_text('not a bag\n', encoding='utf-8')
    bad = ('bad/corrupt.mcap', 'bad/truncated.mcap', 'bad/foreign.mcap', 'bad/notes.mcap',
           'bad/missing.mcap')
    rows += [{'bag': cell, 'params': params_cell(DRIVE_PARAMS), 'vehicle': '', 'tags': 'bad'}
             for cell in bad]
    manifest = root / 'manifest.csv'
    with manifest.open('w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=['bag', 'params', 'vehicle', 'tags'])
        writer.writeheader()
        writer.writerows(rows)
    return Fleet(root=root, manifest=manifest, good=good, bad=bad, long=long)
