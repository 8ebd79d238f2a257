"""Finding the estimator's input topics (and any truth topics) in a bag.

A channel is an input when its type is the input's type (``pkg/msg/Type`` or ``pkg/Type``) and
its topic ends in the input's relative name, so ``/wheel_speeds`` and ``/car1/wheel_speeds``
both match; all three inputs must share one namespace. A bag with several namespaces needs the
namespace chosen. The outputs go to the same namespace.

The schema of each input and truth channel must have the fields of the installed definition
(:func:`~tract_estimator.messages.definitions.definition_difference`): a different definition
under our type name (a WheelSpeeds of strings, a float64 gear, float32 wheel speeds) is
refused, naming the topic and the field, rather than read as ours.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import SCHEMA_ENCODING, BagChannel
from tract_estimator.messages.definitions import definition_difference
from tract_estimator.messages.errors import MessageDefinitionError
from tract_estimator.messages.topics import INPUT_TOPICS, TRUTH_TOPICS, topic_name, type_short_name


@dataclass(frozen=True, slots=True)
class BagTopics:
    """The topics a replay reads, by relative name.

    Attributes:
        namespace: Namespace of the inputs ('' for the root namespace).
        inputs: Relative input name (``wheel_speeds``) -> absolute topic in the bag.
        truth: Relative truth name (``truth/wheel_loads``) -> absolute topic, those present.
    """

    namespace: str
    inputs: dict[str, str]
    truth: dict[str, str]


def _namespace_of(topic: str, relative: str) -> str | None:
    """The namespace if ``topic`` is ``<namespace>/<relative>``, else None."""
    suffix = '/' + relative
    if topic == suffix:
        return ''
    if topic.endswith(suffix):
        return topic[:-len(suffix)]
    return None


def find_topics(channels: Sequence[BagChannel], *, source: str,
                namespace: str | None = None) -> BagTopics:
    """Match the bag's channels to the three inputs (and the truth topics, when present).

    Args:
        channels: The bag's channels.
        source: The bag's path, for error messages.
        namespace: Use the inputs under this namespace; None to accept the only one there is.

    Raises:
        BagError: An input is missing or has the wrong type, or the namespace is ambiguous.
    """
    wanted = None if namespace is None else topic_name(namespace, 'x')[:-2]
    candidates: dict[str, dict[str, str]] = {}
    wrong_type: list[str] = []
    for channel in channels:
        for relative, type_name in INPUT_TOPICS.items():
            found = _namespace_of(channel.topic, relative)
            if found is None or (wanted is not None and found != wanted):
                continue
            if type_short_name(channel.type_name) != type_short_name(type_name):
                wrong_type.append(f'{channel.topic} has type {channel.type_name or "(none)"}, '
                                  f'expected {type_name}')
                continue
            candidates.setdefault(found, {})[relative] = channel.topic
    complete = {found: inputs for found, inputs in candidates.items()
                if len(inputs) == len(INPUT_TOPICS)}
    if not complete:
        where = f' under namespace {wanted or "/"}' if wanted is not None else ''
        missing = [relative for relative in INPUT_TOPICS
                   if not any(relative in inputs for inputs in candidates.values())]
        problems = [f'no {relative} topic of type {INPUT_TOPICS[relative]}{where}'
                    for relative in missing] or [
            f'inputs split across namespaces {sorted(candidates)}']
        problems.extend(wrong_type)
        topics = ', '.join(sorted({channel.topic for channel in channels})) or 'none'
        raise BagError(f'{source}: {"; ".join(problems)} (topics in the bag: {topics})')
    if len(complete) > 1:
        names = ', '.join(found or '/' for found in sorted(complete))
        raise BagError(f'{source}: inputs under several namespaces ({names}); choose one '
                       'with --namespace')
    found_namespace, inputs = next(iter(complete.items()))
    by_topic = {channel.topic: channel for channel in channels}
    truth = {}
    for relative, type_name in TRUTH_TOPICS.items():
        topic = topic_name(found_namespace, relative)
        truth_channel = by_topic.get(topic)
        if truth_channel and (type_short_name(truth_channel.type_name)
                              == type_short_name(type_name)):
            truth[relative] = topic
    for relative, topic in (*inputs.items(), *truth.items()):
        _check_schema(by_topic[topic], {**INPUT_TOPICS, **TRUTH_TOPICS}[relative], source)
    return BagTopics(namespace=found_namespace, inputs=inputs, truth=truth)


def _check_schema(channel: BagChannel, type_name: str, source: str) -> None:
    """Refuse a ``ros2msg`` schema whose fields are not those of the installed ``type_name``.

    Other schema encodings are left to the decoder, which refuses them with its own message.
    """
    if channel.schema_encoding != SCHEMA_ENCODING:
        return
    try:
        text = channel.schema_data.decode('utf-8')
        difference = definition_difference(type_name, text)
    except UnicodeDecodeError:
        difference = 'the schema is not UTF-8 text'
    except MessageDefinitionError as err:
        raise BagError(f'{source}: topic {channel.topic}: {err}') from err
    if difference is not None:
        raise BagError(f'{source}: topic {channel.topic}: its schema of {channel.type_name} is '
                       f'not the installed definition ({difference}); a bag of another '
                       'definition under this type name is not read')
