"""docs/foxglove/tract_estimator.json names only topics and fields that exist."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from tract_estimator.messages.layouts import LAYOUTS
from tract_estimator.messages.topics import INPUT_TOPICS, OUTPUT_TOPICS, TRUTH_TOPICS

LAYOUT = Path(__file__).resolve().parents[2] / 'docs' / 'foxglove' / 'tract_estimator.json'
TOPICS = {**INPUT_TOPICS, **OUTPUT_TOPICS, **TRUTH_TOPICS}
_PATH = re.compile(r'^/(?P<topic>[a-z_/]+)\.(?P<field>[a-z_]+)(\[(?P<index>\d+)\])?$')


def _panel_ids(tree: Any) -> Iterator[str]:
    if isinstance(tree, str):
        yield tree
    else:
        yield from _panel_ids(tree['first'])
        yield from _panel_ids(tree['second'])


def _message_paths(config: dict[str, Any]) -> Iterator[str]:
    for entry in config.get('paths', ()):
        yield entry['value']


def test_every_path_names_a_topic_and_field_of_ours() -> None:
    """Each message path is /topic.field[index] of a topic in our table and its layout."""
    document = json.loads(LAYOUT.read_text(encoding='utf-8'))
    paths = [path for config in document['configById'].values()
             for path in _message_paths(config)]
    assert len(paths) >= 20
    for path in paths:
        match = _PATH.match(path)
        assert match is not None, path
        assert match['topic'] in TOPICS, path
        fields = {field.name: field for field in LAYOUTS[TOPICS[match['topic']]].fields}
        assert match['field'] in fields, path
        count = fields[match['field']].count
        if match['index'] is None:
            assert count == 1, f'{path}: an array needs an index'
        else:
            assert int(match['index']) < count, path


def test_layout_shows_the_outputs_and_every_panel_is_placed() -> None:
    """Margin, limit against force, slip, friction, loads, cap against torque; no stray panel."""
    document = json.loads(LAYOUT.read_text(encoding='utf-8'))
    placed = list(_panel_ids(document['layout']))
    assert sorted(placed) == sorted(document['configById'])
    shown = {path for config in document['configById'].values()
             for path in _message_paths(config)}
    assert {'/traction_state.margin', '/traction_state.drive_force_n',
            '/traction_state.traction_limit_n', '/traction_state.slip_ratio[2]',
            '/friction_estimate.friction_coefficient', '/wheel_loads.rear_left',
            '/torque_cap.max_torque_nm', '/engine_torque.torque_nm'} <= shown
