"""The generated classes and installed definitions of tract_estimator_msgs: docs/interfaces.md."""

from __future__ import annotations

from pathlib import Path

import pytest
import tract_estimator_msgs.msg
from ament_index_python.packages import get_package_share_directory

from tests.msgs.interface_table import (
    INPUT_MESSAGES,
    MESSAGE_CONSTANTS,
    MESSAGE_FIELDS,
    rosidl_type_name,
)

SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / 'msg_defs' / 'msg'


def test_package_defines_exactly_the_listed_messages() -> None:
    """msg_defs/msg holds one .msg file per message of the table, and no other."""
    assert sorted(path.stem for path in SOURCE_MSG_DIR.glob('*.msg')) == sorted(MESSAGE_FIELDS)


@pytest.mark.parametrize('message', sorted(MESSAGE_FIELDS))
def test_fields_and_types_match_interfaces(message: str) -> None:
    """Fields come in the listed order with the listed types; only outputs may have more."""
    actual = list(getattr(tract_estimator_msgs.msg, message).get_fields_and_field_types().items())
    expected = [(field, rosidl_type_name(msg_type)) for field, msg_type in MESSAGE_FIELDS[message]]
    if message in INPUT_MESSAGES:
        assert actual == expected
    else:
        assert actual[: len(expected)] == expected


@pytest.mark.parametrize('message', sorted(MESSAGE_FIELDS))
def test_constants_match_interfaces(message: str) -> None:
    """Each message defines exactly the listed constants, with the listed values."""
    cls = getattr(tract_estimator_msgs.msg, message)
    expected = MESSAGE_CONSTANTS.get(message, {})
    names = {name for name in dir(cls) if name.isupper() and name != 'SLOT_TYPES'}
    assert names == set(expected)
    for name, value in expected.items():
        assert getattr(cls, name) == value
        assert type(getattr(cls, name)) is int


def test_installed_definitions_match_sources() -> None:
    """The installed .msg files are byte for byte those of msg_defs/msg."""
    installed_dir = Path(get_package_share_directory('tract_estimator_msgs')) / 'msg'
    installed = {path.name: path.read_bytes() for path in installed_dir.glob('*.msg')}
    sources = {path.name: path.read_bytes() for path in SOURCE_MSG_DIR.glob('*.msg')}
    assert sorted(installed) == sorted(sources)
    for name, content in sources.items():
        assert installed[name] == content, f'{installed_dir / name} differs from the source'
