"""Message definitions and type hashes of installed ROS 2 interfaces, as rosbag2 records them.

rosbag2 stores each topic's type in an MCAP schema of encoding ``ros2msg``: the type's ``.msg``
text followed by every type it depends on, each preceded by a line of 80 ``=`` and a line
``MSG: pkg/Type`` (``rosbag2_cpp`` ``LocalMessageDefinitionSource``). The channel carries the
type's RIHS01 hash, which ``rosidl`` writes into ``share/<pkg>/msg/<Type>.json``. Both are read
from the installed interface packages, found through ``AMENT_PREFIX_PATH`` and, failing that, the
prefix of the running Python environment, so nothing here is hard-coded.

:func:`definition_difference` compares a bag's schema with the installed definition, field by
field, through ``rosbags``' public ``.msg`` parser.
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import TypesysError, get_types_from_msg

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


def _field_types(text: str, type_name: str) -> dict[str, list[tuple[str, Any]]]:
    """Each type a ``ros2msg`` schema defines -> its fields (name, rosbags' type description)."""
    types = get_types_from_msg(text, type_name)
    return {name: list(fields) for name, (_, fields) in types.items()}


def _type_text(description: Any) -> str:
    """A field type as a ``.msg`` file writes it (``float64``, ``float64[4]``, ``string<=8``)."""
    node, detail = description
    if node == Nodetype.BASE:
        name, bound = detail
        return f'{name}<={bound}' if bound else str(name)
    if node == Nodetype.NAME:
        return str(detail)
    subtype, size = detail
    if node == Nodetype.ARRAY:
        return f'{_type_text(subtype)}[{size}]'
    return f'{_type_text(subtype)}[<={size}]' if size else f'{_type_text(subtype)}[]'


def _nested_name(description: Any) -> str | None:
    node, detail = description
    if node == Nodetype.NAME:
        return str(detail)
    if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _nested_name(detail[0])
    return None


def definition_difference(type_name: str, schema_text: str) -> str | None:
    """How a bag's ``ros2msg`` schema of ``type_name`` differs from the installed definition.

    The fields are compared, in order, by name and type, in the type and in every type it
    nests that the schema defines (comments, constants, default values and the text's layout do
    not change the bytes, so they may differ). rosbag2, ``mcap_ros2`` and ``rosbags`` write the
    same fields for the same type, so their bags pass.

    Returns:
        None for the same fields; otherwise one line naming the first field that differs
        (``field header.frame_id: the bag's schema calls it fWame_id``).

    Raises:
        MessageDefinitionError: ``type_name`` is not installed here.
    """
    ours = message_definition(type_name)
    if schema_text == ours.text:
        return None
    try:
        theirs = _field_types(schema_text, ours.type_name)
    except TypesysError as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        return f'the schema does not parse as a ros2msg definition ({first.rstrip(":")})'
    except RecursionError:
        return 'the schema does not parse as a ros2msg definition (nested too deeply)'
    expected = _field_types(ours.text, ours.type_name)

    def compare(name: str, path: str) -> str | None:
        mine, other = expected.get(name), theirs.get(name)
        if mine is None or other is None:  # a type the schema does not define: not checked
            return None
        for index, (field_name, description) in enumerate(mine):
            where = f'{path}{field_name}'
            if index >= len(other):
                return f'field {where}: missing from the bag\'s schema'
            other_name, other_description = other[index]
            if other_name != field_name:
                return f'field {where}: the bag\'s schema has {other_name} in its place'
            if _type_text(other_description) != _type_text(description):
                return (f'field {where}: {_type_text(other_description)} in the bag\'s schema, '
                        f'{_type_text(description)} in the installed definition')
            nested = _nested_name(description)
            if nested is not None:
                found = compare(nested, f'{where}.')
                if found is not None:
                    return found
        if len(other) > len(mine):
            return f'field {path}{other[len(mine)][0]}: not in the installed definition'
        return None

    return compare(ours.type_name, '')
