"""ROS parameter YAML read the way rcl reads it, so that the ``tract`` commands and the node agree.

The node's parameter file is read by ``rcl_yaml_param_parser`` (``parse.c``, Jazzy), which walks
libyaml's events and types each scalar itself (``get_value``), not by YAML 1.1 or 1.2 rules. This
module walks the same events (PyYAML's parser, libyaml's when PyYAML has it) and applies the
same rules, in rcl's order:

1. a scalar tagged ``!!str``, or quoted (``'...'``, ``"..."``), is a string;
2. ``y Y yes Yes YES true True TRUE on On ON`` are true, ``n N no No NO false False FALSE off
   Off OFF`` false; no other spelling is a bool;
3. what C's ``strtoll(value, &end, 0)`` takes whole, without overflow, is an integer: ``+5``,
   ``0x10`` (16), ``010`` (octal 8), ``-0``; not ``1_000``, ``0o10`` or ``0b1``;
4. what ``strtod`` takes whole without ``ERANGE`` is a double: ``1e3``, ``.5``, ``5.``,
   ``1.79169e3``, ``08`` (8.0: not octal), ``0x1p3`` (8.0), an integer beyond int64 (``1e+20``),
   ``inf``, ``infinity``, ``nan``, ``nan(123)``, and YAML's ``.inf``, ``-.inf``, ``.nan``; not
   ``1e309`` (overflow) nor a subnormal such as ``5e-324`` (underflow), which stay strings;
5. anything else is a string, ``~`` and ``null`` included (rcl has no null).

Other tags (``!!float 1``) are ignored, as rcl ignores them. The file's structure follows rcl
too: libyaml's encodings (UTF-8, with or without a byte-order mark, and UTF-16 with one); a
plain scalar with no value is an error; a sequence holds values of one type (``[1.0, 2]`` is an
error) and ``[]`` has no type (rcl then sets no value at all); aliases (``*name``) are refused,
anchors ignored; every document of a multi-document file counts, later values overriding earlier
ones; a mapping key repeated merges with the earlier one (``vehicle:`` twice sets both blocks'
parameters). Nesting deeper than :data:`MAX_DEPTH` is refused here (rcl has libyaml's limit).
Every problem is a :class:`RclYamlError` whose message is one line.
"""

from __future__ import annotations

import math
import re
import sys
from fractions import Fraction
from typing import TYPE_CHECKING

import yaml

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

MAX_DEPTH = 100
"""Deepest nesting of mappings and sequences accepted (a parameter file needs about six)."""

PARAMS_KEY = 'ros__parameters'
"""The key under which a node's parameters start; rcl compares only its first 15 characters."""

_STR_TAG = 'tag:yaml.org,2002:str'
_TRUE = frozenset(('Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'))
_FALSE = frozenset(('N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'))
_YAML_SPECIAL = frozenset(
    f'{sign}.{word}' for sign in ('', '+', '-') for word in ('inf', 'Inf', 'INF')) | frozenset(
    ('.nan', '.NaN', '.NAN'))
_C_SPACE = ' \t\n\v\f\r'
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1
_STRTOLL = re.compile(r'([+-]?)(?:0[xX]([0-9a-fA-F]+)|(0[0-7]*)|([1-9][0-9]*))')
_DECIMAL = re.compile(r'([+-]?)((?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)')
_HEX = re.compile(r'([+-]?)0[xX]([0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)'
                  r'(?:[pP]([+-]?[0-9]+))?')
_WORD = re.compile(r'([+-]?)(inf(?:inity)?|nan(?:\([0-9A-Za-z_]*\))?)', re.IGNORECASE)

Value = bool | int | float | str
"""A typed scalar, as rcl types it."""


class RclYamlError(ValueError):
    """A parameter file rcl would refuse; the message is one line."""


def _strtoll(text: str) -> int | None:
    """``strtoll(text, &end, 0)`` when it consumes all of ``text`` without overflow."""
    match = _STRTOLL.fullmatch(text.lstrip(_C_SPACE))
    if match is None:
        return None
    sign, hexadecimal, octal, decimal = match.groups()
    if hexadecimal is not None:
        value = int(hexadecimal, 16)
    elif octal is not None:
        value = int(octal, 8)
    else:
        value = int(decimal)
    value = -value if sign == '-' else value
    return value if _INT64_MIN <= value <= _INT64_MAX else None


_DBL_MIN = sys.float_info.min


def _underflows(magnitude: float, mantissa_nonzero: bool, exact: Callable[[], Fraction]) -> bool:
    """Whether glibc's strtod sets ERANGE: nonzero, below DBL_MIN before rounding, inexact.

    ``magnitude`` is the correctly rounded result; ``exact`` gives the literal's exact value,
    called only when the result is a nonzero number near DBL_MIN (its exponent is bounded then).
    """
    if magnitude > _DBL_MIN or not mantissa_nonzero:
        return False
    if magnitude == 0.0:
        return True
    value = exact()
    return value < Fraction(_DBL_MIN) and Fraction(magnitude) != value


def _strtod_decimal(sign: str, digits: str) -> float | None:
    result = float(digits)
    mantissa = re.split('[eE]', digits, maxsplit=1)[0]
    if math.isinf(result) or _underflows(result, mantissa.strip('0.') != '',
                                         lambda: Fraction(digits)):
        return None
    return -result if sign == '-' else result


def _strtod_hex(sign: str, mantissa: str, exponent: str | None) -> float | None:
    whole, _, fraction = mantissa.partition('.')
    try:
        result = float.fromhex(f'0x{mantissa}p{exponent or 0}')
    except OverflowError:
        return None

    def exact() -> Fraction:
        return Fraction(int(whole + fraction, 16)) * Fraction(2) ** (
            int(exponent or 0) - 4 * len(fraction))

    if math.isinf(result) or _underflows(result, (whole + fraction).strip('0') != '', exact):
        return None
    return -result if sign == '-' else result


def _strtod(text: str) -> float | None:
    """``strtod(text, &end)`` (glibc, C locale) when it consumes all of ``text``, errno 0."""
    if text in _YAML_SPECIAL:  # rcl's own spellings: strtod of the letters, then the sign
        value = math.nan if text.endswith(('nan', 'NaN', 'NAN')) else math.inf
        return -value if text.startswith('-') else value
    body = text.lstrip(_C_SPACE)
    if match := _WORD.fullmatch(body):
        sign, word = match.groups()
        value = math.inf if word[:1] in 'iI' else math.nan
        return -value if sign == '-' else value
    if match := _HEX.fullmatch(body):
        return _strtod_hex(*match.groups())
    if match := _DECIMAL.fullmatch(body):
        return _strtod_decimal(*match.groups())
    return None


def scalar_value(text: str, *, quoted: bool = False, str_tag: bool = False) -> Value:
    """The value rcl gives a scalar: string, bool, integer or double, in that order of rules.

    Args:
        text: The scalar as libyaml hands it over (quotes and indentation removed).
        quoted: Whether it was single- or double-quoted.
        str_tag: Whether it carried the ``!!str`` tag.
    """
    if str_tag or quoted:
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if text:
        integer = _strtoll(text)
        if integer is not None:
            return integer
        number = _strtod(text)
        if number is not None:
            return number
    return text


def _where(event: yaml.Event) -> str:
    mark = event.start_mark
    return f'at line {mark.line + 1}' if mark is not None else 'in the file'


def _yaml_problem(err: yaml.YAMLError) -> str:
    if isinstance(err, yaml.reader.ReaderError):
        return (f'not readable as YAML text at byte {err.position}: {err.reason} (a parameter '
                'file is UTF-8, or UTF-16 with a byte-order mark)')
    if isinstance(err, yaml.MarkedYAMLError):
        mark = err.problem_mark or err.context_mark
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        context = f'{err.context}: ' if err.context else ''
        return f'not valid YAML{where}: {context}{err.problem}'
    return f'not valid YAML: {" ".join(str(err).split())}'


class _Walker:
    """Builds the nested mapping of a parameter file from libyaml's events, as rcl would."""

    def __init__(self) -> None:
        self.root: dict[str, object] = {}
        # Each frame: the container being filled and, for a mapping, the key awaiting a value.
        self.frames: list[tuple[dict[str, object] | list[Value], str | None]] = []
        self.in_params = 0  # depth at which a ros__parameters block began (0: not inside)
        self.flow = 0  # how many of the open containers are flow style, [...] or {...}
        self.flow_frames: list[bool] = []  # per frame: opened in flow style

    def _value_allowed(self, event: yaml.Event) -> None:
        if not self.in_params:
            raise RclYamlError(f'a value before {PARAMS_KEY} {_where(event)} (node names '
                               f'must lead to a {PARAMS_KEY} mapping)')

    def _key_taken(self, key: str) -> None:
        container, _ = self.frames[-1]
        assert isinstance(container, dict)
        self.frames[-1] = (container, key)

    def scalar(self, event: yaml.ScalarEvent) -> None:
        container, key = self.frames[-1]
        quoted = event.style in ("'", '"')
        if self.flow and not event.style and ':' in event.value:  # plain: None or ''
            # rcl's libyaml ends the scalar at the ':' in a flow collection and fails.
            raise RclYamlError(f"{key or 'a sequence entry'}: {event.value} {_where(event)}: "
                               "rcl cannot read an unquoted ':' inside [...] or {...}; quote "
                               f"it: '{event.value}'")
        if isinstance(container, dict) and key is None:
            if not event.value:
                raise RclYamlError(f'an empty key {_where(event)}')
            self._key_taken(event.value)
            return
        self._value_allowed(event)
        if not quoted and not event.value:
            raise RclYamlError(f'{key or "a sequence entry"}: no value {_where(event)}')
        value = scalar_value(event.value, quoted=quoted, str_tag=event.tag == _STR_TAG)
        if isinstance(container, dict):
            assert key is not None
            container[key] = value
            self.frames[-1] = (container, None)
            return
        if container and type(container[0]) is not type(value):
            raise RclYamlError(f'a sequence must hold values of one type: {value!r} '
                               f'{_where(event)} follows {container[0]!r}')
        container.append(value)

    def start(self, event: yaml.Event, container: dict[str, object] | list[Value]) -> None:
        if len(self.frames) >= MAX_DEPTH:
            raise RclYamlError(f'nested deeper than {MAX_DEPTH} levels {_where(event)}')
        if not self.frames:
            if isinstance(container, list):
                raise RclYamlError('expected a mapping of node names to ros__parameters, '
                                   f'found a sequence {_where(event)}')
            self.frames.append((self.root, None))  # every document fills the same root
            self.flow_frames.append(bool(getattr(event, 'flow_style', False)))
            self.flow += self.flow_frames[-1]
            return
        parent, key = self.frames[-1]
        if isinstance(parent, list):
            raise RclYamlError(f'a sequence may hold only scalars {_where(event)}')
        if key is None:
            raise RclYamlError(f'a mapping or sequence as a key {_where(event)}')
        if isinstance(container, list):
            self._value_allowed(event)
            parent[key] = container
        else:
            existing = parent.get(key)
            # A key given twice merges, as rcl adds each parameter by its full name.
            container = existing if isinstance(existing, dict) else container
            parent[key] = container
            if not self.in_params and key.startswith(PARAMS_KEY):
                self.in_params = len(self.frames) + 1
        self.frames[-1] = (parent, None)
        self.frames.append((container, None))
        self.flow_frames.append(bool(getattr(event, 'flow_style', False)))
        self.flow += self.flow_frames[-1]

    def end(self) -> None:
        self.frames.pop()
        self.flow -= self.flow_frames.pop()
        if self.in_params and len(self.frames) < self.in_params:
            self.in_params = 0


def _events(data: bytes) -> Iterator[yaml.Event]:
    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    return yaml.parse(data, Loader=loader)


def parse(data: bytes) -> dict[str, object]:
    """The nested mapping of a parameter file's bytes, every document merged, typed as by rcl.

    Raises:
        RclYamlError: The file is not YAML, uses what rcl refuses, or is nested too deep.
    """
    walker = _Walker()
    try:
        for event in _events(data):
            if isinstance(event, yaml.AliasEvent):
                raise RclYamlError(f'an alias (*{event.anchor}) {_where(event)}: rcl does not '
                                   'support aliases')
            if isinstance(event, yaml.ScalarEvent):
                if not walker.frames:
                    raise RclYamlError('expected a mapping of node names to ros__parameters, '
                                       f'found a scalar {_where(event)}')
                walker.scalar(event)
            elif isinstance(event, yaml.MappingStartEvent):
                walker.start(event, {})
            elif isinstance(event, yaml.SequenceStartEvent):
                walker.start(event, [])
            elif isinstance(event, yaml.MappingEndEvent | yaml.SequenceEndEvent):
                walker.end()
    except yaml.YAMLError as err:
        raise RclYamlError(_yaml_problem(err)) from err
    return walker.root


def parse_value(text: str) -> Value | list[Value]:
    """A value written on a command line (``-p name:=value``), typed as rcl types it there.

    rcl reads such a value as a YAML scalar or a sequence of scalars of one type, with the
    rules of :func:`scalar_value`. Raises RclYamlError for anything else.
    """
    found: list[Value] = []
    sequence: list[Value] | None = None
    try:
        for event in _events(text.encode('utf-8')):
            if isinstance(event, yaml.AliasEvent | yaml.MappingStartEvent):
                raise RclYamlError(f'{text!r}: a value is a scalar or a list of scalars')
            if isinstance(event, yaml.SequenceStartEvent):
                if sequence is not None or found:
                    raise RclYamlError(f'{text!r}: a list may hold only scalars')
                sequence = []
            elif isinstance(event, yaml.ScalarEvent):
                quoted = event.style in ("'", '"')
                if not quoted and not event.value:
                    raise RclYamlError(f'{text!r}: no value')
                value = scalar_value(event.value, quoted=quoted, str_tag=event.tag == _STR_TAG)
                target = found if sequence is None else sequence
                if target and type(target[0]) is not type(value):
                    raise RclYamlError(f'{text!r}: a list must hold values of one type')
                target.append(value)
    except yaml.YAMLError as err:
        raise RclYamlError(_yaml_problem(err)) from err
    if sequence is not None:
        return sequence
    if len(found) != 1:
        raise RclYamlError(f'{text!r}: no value' if not found else f'{text!r}: one value')
    return found[0]
