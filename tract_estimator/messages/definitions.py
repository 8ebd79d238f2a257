"""Message definitions and type hashes of installed ROS 2 interfaces, as rosbag2 records them.

rosbag2 stores each topic's type in an MCAP schema of encoding ``ros2msg``: the type's ``.msg``
text followed by every type it depends on, each preceded by a line of 80 ``=`` and a line
``MSG: pkg/Type`` (``rosbag2_cpp`` ``LocalMessageDefinitionSource``). The channel carries the
type's RIHS01 hash, which ``rosidl`` writes into ``share/<pkg>/msg/<Type>.json``. Both are read
from the installed interface packages, found through ``AMENT_PREFIX_PATH`` and, failing that, the
prefix of the running Python environment, so nothing here is hard-coded.
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from tract_estimator.messages.errors import MessageDefinitionError

DEFINITION_SEPARATOR = '=' * 80 + '\n'
"""The line rosbag2 writes before each dependency of a ``ros2msg`` schema."""

# The field-type pattern and primitive set of rosbag2's LocalMessageDefinitionSource, so that
# the dependency order (depth first, each type's dependencies sorted) is the same as its.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'})


@dataclass(frozen=True, slots=True)
class MessageDefinition:
    """What a bag needs to describe one message type.

    Attributes:
        type_name: Full type name, ``pkg/msg/Type``.
        text: The ``ros2msg`` schema text with every dependency appended.
        type_hash: ``RIHS01_<sha256 hex>`` of the type, from its installed ``.json``.
    """

    type_name: str
    text: str
    type_hash: str


def _prefixes() -> list[Path]:
    found = [Path(entry) for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
             if entry]
    found.append(Path(sys.prefix))
    return found


def _split_type(type_name: str) -> tuple[str, str]:
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], parts[1]
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    raise MessageDefinitionError(f'message type {type_name!r}: expected pkg/msg/Type or pkg/Type')


def _interface_file(package: str, type_short: str, suffix: str) -> Path:
    searched = []
    for prefix in _prefixes():
        candidate = prefix / 'share' / package / 'msg' / f'{type_short}{suffix}'
        if candidate.is_file():
            return candidate
        searched.append(str(prefix))
    raise MessageDefinitionError(
        f'message type {package}/msg/{type_short}: no {type_short}{suffix} installed under '
        f'share/{package}/msg/ of {", ".join(searched)} (source the ROS workspace that built '
        'it, or set AMENT_PREFIX_PATH)')


def _dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


@cache
def message_definition(type_name: str) -> MessageDefinition:
    """The schema text and type hash of an installed message type, e.g. ``std_msgs/msg/Header``.

    Raises:
        MessageDefinitionError: The type's ``.msg`` or ``.json`` is not installed.
    """
    package, short = _split_type(type_name)
    full_name = f'{package}/msg/{short}'
    seen: set[str] = set()

    def append(dependency_package: str, dependency_short: str) -> str:
        text = _interface_file(dependency_package, dependency_short, '.msg').read_text(
            encoding='utf-8')
        result = text
        for dependency in _dependencies(text, dependency_package):
            if dependency in seen:
                continue
            seen.add(dependency)
            sub_package, sub_short = _split_type(dependency)
            result += '\n' + DEFINITION_SEPARATOR + f'MSG: {dependency}\n'
            result += append(sub_package, sub_short)
        return result

    text = append(package, short)
    description = json.loads(_interface_file(package, short, '.json').read_text(
        encoding='utf-8'))
    hashes = {entry['type_name']: entry['hash_string']
              for entry in description.get('type_hashes', [])}
    if full_name not in hashes:
        raise MessageDefinitionError(
            f'message type {full_name}: its {short}.json has no type_hashes entry for it')
    return MessageDefinition(type_name=full_name, text=text, type_hash=hashes[full_name])
