"""docs/interfaces.md states the interface that is built: messages, topics, example parameters.

The page is the public contract for users of a clone; these tests keep it from drifting from
``msg_defs/``, the node's topics (``tests/msgs/interface_table.py``, itself checked against
the installed messages) and ``config/default.yaml``.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from tests.msgs.interface_table import MESSAGE_CONSTANTS, MESSAGE_FIELDS, TOPICS

REPO = Path(__file__).resolve().parents[2]
PAGE = REPO / 'docs' / 'interfaces.md'

_FIELD = re.compile(r'^(?P<type>[\w/]+(?:\[\d+\])?)\s+(?P<name>\w+)'
                    r'(?:=(?P<value>-?\d+))?\s*(?:#.*)?$')
"""One line of a .msg definition: ``type name``, ``type NAME=value``, then a comment."""


def _section(title: str) -> str:
    text = PAGE.read_text(encoding='utf-8')
    start = text.index(f'\n## {title}')
    end = text.find('\n## ', start + 1)
    return text[start:end if end >= 0 else len(text)]


def _code_blocks(section: str) -> list[str]:
    return re.findall(r'^```[a-z]*\n(.*?)^```', section, flags=re.MULTILINE | re.DOTALL)


def _messages() -> dict[str, tuple[list[tuple[str, str]], dict[str, int]]]:
    """Each message of the page's interface-package section: its fields and its constants."""
    found: dict[str, tuple[list[tuple[str, str]], dict[str, int]]] = {}
    current: tuple[list[tuple[str, str]], dict[str, int]] | None = None
    for block in _code_blocks(_section('Interface package')):
        for line in block.splitlines():
            title = re.match(r'^# (\w+)\.msg', line)
            if title:
                current = found.setdefault(title.group(1), ([], {}))
                continue
            match = _FIELD.match(line.strip())
            if not match or current is None:
                continue
            if match['value'] is not None:
                current[1][match['name']] = int(match['value'])
            else:
                current[0].append((match['name'], match['type']))
    return found


def test_the_page_lists_every_message_field_and_constant() -> None:
    """Each message's fields (in order, with types) and constants are those of msg_defs."""
    messages = _messages()
    assert sorted(messages) == sorted(MESSAGE_FIELDS)
    for name, (fields, constants) in messages.items():
        assert fields == list(MESSAGE_FIELDS[name]), name
        assert constants == MESSAGE_CONSTANTS.get(name, {}), name


def test_the_page_lists_every_topic_with_its_direction_and_qos() -> None:
    """The topic table has the node's topics, types, directions and QoS classes."""
    rows = re.findall(r'^\| `([\w/]+)` \| (\S+) \| (in|out) \| ([^|]+) \|$',
                      _section('Topics'), flags=re.MULTILINE)
    listed = {name: (message, direction, qos.strip()) for name, message, direction, qos in rows}
    for topic in TOPICS:
        message, direction, qos = listed.pop(topic.name)
        assert (message, direction) == (topic.message, topic.direction), topic.name
        assert qos.startswith('reliable' if topic.qos == 'reliable_last_1' else 'sensor data')
    assert set(listed) == {'/diagnostics'}


def test_the_page_example_parameters_are_config_default() -> None:
    """The parameter example on the page is config/default.yaml, value for value."""
    [block] = _code_blocks(_section('Parameters'))
    default = yaml.safe_load((REPO / 'config' / 'default.yaml').read_text(encoding='utf-8'))
    assert yaml.safe_load(block) == default
