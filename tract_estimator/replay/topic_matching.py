"""Finding the estimator's input topics (and any truth topics) in a bag.

Each input has a topic and a type (``inputs.<input>.topic`` and ``.type`` of the parameter file,
:class:`~tract_estimator.config.inputs.InputsConfig`; by default the relative names
``engine_torque``, ``gear``, ``wheel_speeds`` in the estimator's own types). The bag's topics are
first renamed by the ``--remap FROM:=TO`` rules (:class:`TopicRemap`), as ``ros2 bag play
--remap`` renames what it publishes; then a channel is an input when its type is the input's
(``pkg/msg/Type`` or ``pkg/Type``) and its topic is the input's: for a relative name, a topic that
ends in it, so that ``/wheel_speeds`` and ``/car1/wheel_speeds`` both match; for an absolute one,
that topic exactly. The inputs with relative names must share one namespace; a bag with several
needs the namespace chosen. The outputs go to that namespace (the root when every input topic is
absolute and no namespace is given), as the node's do under ``-r __ns:=``.

The schema of each input in our own type, and of each truth channel, must have the fields of the
installed definition (:func:`~tract_estimator.messages.definitions.definition_difference`): a
different definition under our type name (a WheelSpeeds of strings, a float64 gear, float32
wheel speeds) is refused, naming the topic and the field, rather than read as ours. A standard
type is decoded by its own schema and read by field name.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import SCHEMA_ENCODING, BagChannel
from tract_estimator.config.inputs import InputsConfig, topic_name_problem
from tract_estimator.messages.definitions import definition_difference
from tract_estimator.messages.errors import MessageDefinitionError
from tract_estimator.messages.topics import TRUTH_TOPICS, topic_name, type_short_name
from tract_estimator.runtime import InputName


def _absolute(topic: str) -> str:
    """``topic`` resolved in the root namespace."""
    return topic if topic.startswith('/') else f'/{topic}'


@dataclass(frozen=True, slots=True)
class TopicRemap:
    """One ``FROM:=TO`` rule: the bag's topic ``source`` plays as ``target``.

    Both are absolute; a relative name given on the command line is taken in the root
    namespace, as ``ros2 bag play`` (a node in ``/``) resolves it.
    """

    source: str
    target: str

    @classmethod
    def parse(cls, text: str) -> TopicRemap:
        """Read ``FROM:=TO``; ValueError with a one-line reason if it is not one."""
        source, separator, target = text.partition(':=')
        if not separator:
            raise ValueError(f'--remap {text!r}: must be FROM:=TO, e.g. '
                             '/vehicle/engine/torque_actual:=engine_torque')
        for part in (source, target):
            problem = topic_name_problem(part)
            if problem is not None:
                raise ValueError(f'--remap {text!r}: {part!r} is {problem}')
        return cls(source=_absolute(source), target=_absolute(target))

    def __str__(self) -> str:
        """``FROM:=TO``."""
        return f'{self.source}:={self.target}'


def parse_remaps(texts: Iterable[str]) -> tuple[TopicRemap, ...]:
    """Every ``FROM:=TO`` rule in order; ValueError for a malformed one or a repeated FROM."""
    remaps = tuple(TopicRemap.parse(text) for text in texts)
    sources = [remap.source for remap in remaps]
    for source in sources:
        if sources.count(source) > 1:
            raise ValueError(f'--remap: {source} is remapped more than once')
    return remaps


@dataclass(frozen=True, slots=True)
class BagTopics:
    """The topics a replay reads, by relative name.

    Attributes:
        namespace: Namespace of the inputs ('' for the root namespace).
        inputs: Input name (``wheel_speeds``) -> the topic that carries it in the bag.
        truth: Relative truth name (``truth/wheel_loads``) -> topic in the bag, those present.
        played: Input name -> the topic it plays as (after the remaps): where the node,
            under ``namespace``, subscribes to it.
    """

    namespace: str
    inputs: dict[str, str]
    truth: dict[str, str]
    played: dict[str, str] = field(default_factory=dict)


def _namespace_of(topic: str, relative: str) -> str | None:
    """The namespace if ``topic`` is ``<namespace>/<relative>``, else None."""
    suffix = '/' + relative
    if topic == suffix:
        return ''
    if topic.endswith(suffix):
        return topic[:-len(suffix)]
    return None


def _renamed(channels: Sequence[BagChannel], remaps: Sequence[TopicRemap],
             source: str) -> dict[str, str]:
    """Bag topic -> the topic it plays as; BagError for a remap of a topic the bag lacks."""
    topics = sorted({channel.topic for channel in channels})
    rules = {remap.source: remap.target for remap in remaps}
    missing = [str(remap) for remap in remaps if remap.source not in topics]
    if missing:
        raise BagError(f'{source}: --remap {", ".join(missing)}: the bag has no such topic '
                       f'(topics in the bag: {", ".join(topics) or "none"})')
    return {topic: rules.get(topic, topic) for topic in topics}


def _wanted_problem(name: InputName, inputs: InputsConfig, where: str) -> str:
    topic, type_name = inputs.topic(name), inputs.type_of(name).value
    if topic == name.value:
        return f'no {topic} topic of type {type_name}{where}'
    return f'no {topic} topic of type {type_name}{where} (inputs.{name}.topic)'


def find_topics(channels: Sequence[BagChannel], *, source: str,
                namespace: str | None = None, inputs: InputsConfig | None = None,
                remaps: Sequence[TopicRemap] = ()) -> BagTopics:
    """Match the bag's channels to the three inputs (and the truth topics, when present).

    Args:
        channels: The bag's channels.
        source: The bag's path, for error messages.
        namespace: Use the inputs under this namespace; None to accept the only one there is.
        inputs: The inputs' topics and types (the defaults when None).
        remaps: ``FROM:=TO`` rules applied to the bag's topics first.

    Raises:
        BagError: An input is missing or has the wrong type, two topics carry one input, a
            remap names a topic the bag lacks, or the namespace is ambiguous.
    """
    inputs = inputs or InputsConfig()
    renamed = _renamed(channels, remaps, source)
    wanted = None if namespace is None else topic_name(namespace, 'x')[:-2]
    candidates: dict[str, dict[InputName, list[BagChannel]]] = {}
    absolute: dict[InputName, list[BagChannel]] = {}
    wrong_type: list[str] = []
    for channel in channels:
        played = renamed[channel.topic]
        for name in InputName:
            topic, type_name = inputs.topic(name), inputs.type_of(name).value
            if topic.startswith('/'):
                found: str | None = '' if played == topic else None
            else:
                found = _namespace_of(played, topic)
                if wanted is not None and found != wanted:
                    found = None
            if found is None:
                continue
            if type_short_name(channel.type_name) != type_short_name(type_name):
                shown = channel.topic if played == channel.topic else (
                    f'{channel.topic} (played as {played})')
                wrong_type.append(f'{shown} has type {channel.type_name or "(none)"}, expected '
                                  f'{type_name} (inputs.{name}.type)')
                continue
            target = absolute if topic.startswith('/') else candidates.setdefault(found, {})
            target.setdefault(name, []).append(channel)
    relative = [name for name in InputName if not inputs.topic(name).startswith('/')]
    if not relative:
        candidates = {wanted or '': {}}
    complete = {found: by_name for found, by_name in candidates.items()
                if all(name in by_name for name in relative)}
    missing = [name for name in InputName
               if name not in relative and name not in absolute] if complete else []
    if not complete or missing:
        where = f' under namespace {wanted or "/"}' if wanted is not None else ''
        if not complete:
            missing = [name for name in InputName if name not in absolute and not any(
                name in by_name for by_name in candidates.values())]
        problems = [_wanted_problem(name, inputs, where) for name in missing] or [
            f'inputs split across namespaces {sorted(candidates)}']
        problems.extend(wrong_type)
        topics = ', '.join(sorted(renamed)) or 'none'
        raise BagError(f'{source}: {"; ".join(problems)} (topics in the bag: {topics}; name '
                       'the inputs with --remap FROM:=TO or inputs.<input>.topic and .type)')
    if len(complete) > 1:
        names = ', '.join(found or '/' for found in sorted(complete))
        raise BagError(f'{source}: inputs under several namespaces ({names}); choose one '
                       'with --namespace')
    found_namespace, by_name = next(iter(complete.items()))
    chosen: dict[str, str] = {}
    for name in InputName:
        matches = by_name.get(name) or absolute[name]
        if len({channel.topic for channel in matches}) > 1:
            shown = ', '.join(sorted({channel.topic for channel in matches}))
            raise BagError(f'{source}: several topics play as {name} ({shown}); rename or '
                           'drop all but one with --remap')
        chosen[name.value] = matches[0].topic
    truth_wanted = {topic_name(found_namespace, relative_name): relative_name
                    for relative_name in TRUTH_TOPICS}
    truth = {}
    for channel in channels:
        relative_name = truth_wanted.get(renamed[channel.topic])
        if relative_name is not None and (type_short_name(channel.type_name)
                                          == type_short_name(TRUTH_TOPICS[relative_name])):
            truth[relative_name] = channel.topic
    by_topic = {channel.topic: channel for channel in channels}
    for name in InputName:
        if inputs.type_of(name).native:
            _check_schema(by_topic[chosen[name.value]], inputs.type_of(name).value, source)
    for relative_name, topic in truth.items():
        _check_schema(by_topic[topic], TRUTH_TOPICS[relative_name], source)
    return BagTopics(namespace=found_namespace, inputs=chosen, truth=truth,
                     played={name: renamed[topic] for name, topic in chosen.items()})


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
