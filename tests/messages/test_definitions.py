"""Message definitions and type hashes read from the installed interface packages."""

from __future__ import annotations

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tract_estimator.messages.definitions import DEFINITION_SEPARATOR, message_definition
from tract_estimator.messages.errors import MessageDefinitionError
from tract_estimator.messages.topics import INPUT_TOPICS, OUTPUT_TOPICS

TYPES = sorted({*INPUT_TOPICS.values(), *OUTPUT_TOPICS.values()})


@pytest.mark.parametrize('type_name', TYPES)
def test_hash_matches_the_definition_text(type_name: str) -> None:
    """The installed RIHS01 hash is the one rosbags computes from our schema text."""
    definition = message_definition(type_name)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(definition.text, type_name))
    assert definition.type_hash.startswith('RIHS01_')
    assert store.hash_rihs01(type_name) == definition.type_hash


def test_dependencies_follow_rosbag2_layout() -> None:
    """Dependencies come depth first, each after a separator and a ``MSG:`` line."""
    text = message_definition('tract_estimator_msgs/msg/WheelSpeeds').text
    blocks = text.split(DEFINITION_SEPARATOR)
    assert blocks[0].endswith('float64 rear_right       # [rad/s]\n\n')
    assert blocks[1].startswith('MSG: std_msgs/Header\n')
    assert blocks[2].startswith('MSG: builtin_interfaces/Time\n')
    assert len(blocks) == 3


def test_short_and_full_names_agree() -> None:
    """``pkg/Type`` and ``pkg/msg/Type`` name the same definition."""
    assert (message_definition('std_msgs/Header')
            == message_definition('std_msgs/msg/Header'))


def test_unknown_type_names_the_search_path() -> None:
    """A type that is not installed is a MessageDefinitionError naming what was searched."""
    with pytest.raises(MessageDefinitionError, match=r'no Missing\.msg installed'):
        message_definition('tract_estimator_msgs/msg/Missing')
