"""The parameter-file reader against rcl itself: what a node started with the file receives."""

from __future__ import annotations

import array
import ctypes
import math
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.estimator_settings import settings_from_flat
from tract_estimator.config.params_file import (
    load_params,
    parameters_from_bytes,
    params_from_flat,
    read_parameter_file,
)
from tract_estimator.config.rcl_yaml import RclYamlError, parse, parse_value, scalar_value

REPO = Path(__file__).resolve().parents[2]
RWD_TEXT = (REPO / 'config' / 'gillespie_rwd.yaml').read_text(encoding='utf-8')

SCALARS = [
    # doubles, as strtod reads them
    '1.0', '1e3', '1E3', '1.5e+3', '-1.5e-3', '.5', '+.5', '5.', '1.79169e3', '1.0e308',
    '2.2250738585072014e-308', '0.0', '-0.0', '08', '0x1p3', '0x1P-3', '0x.8p1', '0x1.8',
    '99999999999999999999', '9223372036854775808', '0777777777777777777777',
    '0xFFFFFFFFFFFFFFFFF', 'inf', '-inf', 'Inf', 'INF', 'infinity', '-Infinity', 'nan', 'NaN',
    'NAN', '-nan', 'nan(123)', '.inf', '.Inf', '+.inf', '-.inf', '-.INF', '.nan', '.NaN',
    # integers, as strtoll(.., 0) reads them
    '0', '1500', '+5', '-0', '010', '07', '00', '0x10', '0X1A', '-0x10',
    '-9223372036854775808', '9223372036854775807',
    # bools, rcl's spellings only
    'true', 'True', 'TRUE', 'false', 'False', 'FALSE', 'yes', 'Yes', 'YES', 'no', 'No', 'NO',
    'on', 'On', 'ON', 'off', 'Off', 'OFF', 'y', 'Y', 'n', 'N',
    # strings: beyond the double range, YAML 1.1 forms rcl does not know, quoted, tagged
    '1e309', '-1e309', '5e-324', '4.9e-324', '1e-310', '1e-400', '2.2250738585072011e-308',
    '0x1.fffffffffffffp-1023', '1_000', '0o10', '0b1', '1,5', '1e', '0x', '.', '+', 'tRUE',
    '~', 'null', 'NULL', 'infinit', 'nan(', '0x1G', 'rwd', 'a b', "'1.5'", '"yes"', '"\\x41"',
    '!!str 1.5', '!!str yes', '!!float 1', '!!int 1.5', '&anchor 2.5',
    # block scalars are not quoted: typed like plain ones
    '|-\n      5', '>-\n      1.5', '|\n      5',
    # sequences of one type
    '[1.0, 2.5]', '[1, 2]', '[true, no]', '["a", b]', '[.inf, 1e3]', '\n      - 1.0\n      - 2.0',
]
"""Scalars (and sequences) written as ``p<n>: <text>`` in one parameter file."""


def _file(tmp_path: Path, body: str, name: str = 'params.yaml') -> Path:
    path = tmp_path / name
    path.write_text(f'/**:\n  ros__parameters:\n{body}', encoding='utf-8')
    return path


def _same(ours: object, theirs: object) -> bool:
    """Equal in type and value; NaN equals NaN; rclpy's arrays compare as lists."""
    if isinstance(theirs, list | tuple | array.array):
        items = list(theirs)
        return (isinstance(ours, list) and len(ours) == len(items)
                and all(_same(a, b) for a, b in zip(ours, items, strict=True)))
    if type(ours) is not type(theirs):
        return False
    if isinstance(ours, float) and isinstance(theirs, float):
        return (math.isnan(ours) and math.isnan(theirs)) or (
            ours == theirs and math.copysign(1.0, ours) == math.copysign(1.0, theirs))
    return ours == theirs


def rclpy_reads(path: Path, domain_id: int) -> dict[str, object] | None:
    """What a node named tract_estimator started with ``--params-file path`` receives.

    None when rcl refuses the file. This is the independent reference: rcl_yaml_param_parser
    and rclpy's conversion of its result, nothing of ours.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    try:
        rclpy.init(args=['reference', '--ros-args', '--params-file', str(path)],
                   context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
    except Exception:  # noqa: BLE001 -- rcl's refusal, whatever its type
        return None
    try:
        node = Node('tract_estimator', context=context, start_parameter_services=False,
                    automatically_declare_parameters_from_overrides=True)
        try:
            return {name: node.get_parameter(name).value
                    for name in node.get_parameters_by_prefix('')
                    if name not in ('use_sim_time', 'start_type_description_service')}
        finally:
            node.destroy_node()
    finally:
        context.try_shutdown()


def test_every_scalar_is_typed_as_rcl_types_it(tmp_path: Path, ros_domain_id: int) -> None:
    """The table: for each scalar, our reader and a node given the same file agree."""
    body = ''.join(f'    p{index}: {text}\n' for index, text in enumerate(SCALARS))
    path = _file(tmp_path, body)
    reference = rclpy_reads(path, ros_domain_id)
    assert reference is not None, 'rcl refused the table'
    ours = read_parameter_file(path)
    disagreements = [(text, ours.get(f'p{index}'), reference.get(f'p{index}'))
                     for index, text in enumerate(SCALARS)
                     if not _same(ours.get(f'p{index}'), reference.get(f'p{index}'))]
    assert disagreements == []
    assert set(ours) == set(reference)


@pytest.mark.parametrize(('case', 'data'), [
    ('utf-16-le with a byte-order mark', '\ufeff/**:\n  ros__parameters:\n    a: 1.5\n'
     .encode('utf-16-le')),
    ('utf-16-be with a byte-order mark', '\ufeff/**:\n  ros__parameters:\n    a: 1.5\n'
     .encode('utf-16-be')),
    ('utf-8 with a byte-order mark', b'\xef\xbb\xbf/**:\n  ros__parameters:\n    a: 1.5\n'),
    ('two documents, the second overriding', b'/**:\n  ros__parameters:\n    a: 1.5\n'
     b'    b: 2.0\n---\n/**:\n  ros__parameters:\n    b: 3.0\n'),
    ('a group given twice merges', b'/**:\n  ros__parameters:\n    g:\n      a: 1.0\n'
     b'    g:\n      b: 2.0\n'),
    ('a node block and /**', b'/**:\n  ros__parameters:\n    a: 1.0\n    b: 1.0\n'
     b'tract_estimator:\n  ros__parameters:\n    b: 2.0\n'),
    ('dotted keys', b'/**:\n  ros__parameters:\n    g.a: 1.0\n    g:\n      b: [1.0]\n'),
    ('flow mappings', b'{/**: {ros__parameters: {g: {a: 1.0, b: "x"}}}}\n'),
    ('comments and a document end', b'# c\n/**:  # c\n  ros__parameters:\n    a: 1.0 # c\n'
     b'...\n'),
    ("':' in values: quoted in a flow list, plain in a block list and a block value",
     b"/**:\n  ros__parameters:\n    a: ['1:1', \"78:0\"]\n    b:\n      - 1:1\n"
     b'      - 78:0\n    c: http://x\n'),
])
def test_file_structures_are_read_as_rcl_reads_them(tmp_path: Path, ros_domain_id: int,
                                                    case: str, data: bytes) -> None:
    """Encodings, documents, repeated keys and forms: the node and our reader agree."""
    path = tmp_path / 'params.yaml'
    path.write_bytes(data)
    reference = rclpy_reads(path, ros_domain_id)
    assert reference is not None, f'rcl refused {case}'
    ours = read_parameter_file(path)
    assert set(ours) == set(reference), case
    assert all(_same(ours[name], reference[name]) for name in ours), (ours, reference)


@pytest.mark.parametrize(('case', 'data', 'message'), [
    ('an alias', b'/**:\n  ros__parameters:\n    a: &x 1.0\n    b: *x\n', 'an alias (*x)'),
    ('a sequence of two types', b'/**:\n  ros__parameters:\n    a: [1.0, 2]\n',
     'a sequence must hold values of one type'),
    ('a key without a value', b'/**:\n  ros__parameters:\n    a:\n', 'a: no value at line 3'),
    ('a value before ros__parameters', b'/**:\n  a: 1.0\n', 'a value before ros__parameters'),
    ('not UTF-8', b'/**:\n  ros__parameters:\n    a: \xff\xfe 1.0\n',
     'not readable as YAML text at byte'),
    ('UTF-16 without a byte-order mark', '/**:\n  ros__parameters:\n    a: 1.5\n'
     .encode('utf-16-le'), 'not readable as YAML text'),
    ('broken YAML', b'/**:\n  ros__parameters: {a: [1.0\n', 'not valid YAML at line'),
    ("an unquoted ':' in a flow list", b'/**:\n  ros__parameters:\n    a: [1:1, 78:0]\n',
     "1:1 at line 3: rcl cannot read an unquoted ':' inside [...] or {...}; quote it: '1:1'"),
    ("an unquoted ':' in a flow mapping", b'/**:\n  ros__parameters:\n    g: {a: x:y}\n',
     "a: x:y at line 3: rcl cannot read an unquoted ':'"),
])
def test_what_rcl_refuses_is_refused_in_one_line(tmp_path: Path, ros_domain_id: int, case: str,
                                                 data: bytes, message: str) -> None:
    """The files rcl will not load are ParameterFileErrors of one line, never tracebacks."""
    path = tmp_path / 'params.yaml'
    path.write_bytes(data)
    assert rclpy_reads(path, ros_domain_id) is None, f'rcl accepted {case}'
    with pytest.raises(ParameterFileError) as caught:
        read_parameter_file(path)
    [problem] = caught.value.problems
    assert message in problem and '\n' not in problem


def _nested(depth: int) -> bytes:
    return b'/**:\n  ros__parameters:\n    a: ' + b'[' * depth + b'1.0' + b']' * depth + b'\n'


def _billion_laughs() -> bytes:
    lines = [b'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f'a{n}: &a{n} [{", ".join(f"*a{n - 1}" for _ in range(9))}]'.encode()
              for n in range(1, 10)]
    return b'\n'.join(lines) + b'\n/**:\n  ros__parameters:\n    p: *a9\n'


@pytest.mark.parametrize(('case', 'data'), [
    ('non-UTF-8', b'\x80\x81/**:\n'), ('UTF-16 without a mark', 'a: 1\n'.encode('utf-16-le')),
    ('nested 100000 deep', _nested(100_000)), ('nested 200 deep', _nested(200)),
    ('billion laughs', _billion_laughs()), ('a scalar', b'just text\n'),
    ('a sequence', b'- a\n- b\n'), ('empty', b''),
])
def test_hostile_files_give_one_line_and_exit_two(tmp_path: Path, case: str,
                                                  data: bytes) -> None:
    """Item 5 of the issue: one-line errors (exit 2 from the CLI), never a traceback."""
    path = tmp_path / 'hostile.yaml'
    path.write_bytes(data)
    with pytest.raises(ParameterFileError) as caught:
        load_params(path)
    assert all('\n' not in problem for problem in caught.value.problems)
    result = subprocess.run([sys.executable, '-m', 'tract_estimator.cli.main', 'limits',
                             '--params', str(path)], capture_output=True, text=True, timeout=60,
                            check=False, cwd=REPO)
    assert result.returncode == 2, (case, result.stderr)
    assert 'Traceback' not in result.stderr
    assert result.stderr.startswith(f'tract limits: 1 invalid parameter in {path}:')


def test_the_issues_numbers_are_doubles_for_the_cli_too(tmp_path: Path) -> None:
    """1.79169e3 is a double for the CLI, as for the node; 1.0e308 is out of range, not a type."""
    path = tmp_path / 'e.yaml'
    path.write_text(RWD_TEXT.replace('mass_kg: 1791.69', 'mass_kg: 1.79169e3'), encoding='utf-8')
    assert load_params(path).vehicle.mass_kg == 1791.69
    path.write_text(RWD_TEXT.replace('mass_kg: 1791.69', 'mass_kg: 1.0e308'), encoding='utf-8')
    with pytest.raises(ParameterFileError) as caught:
        load_params(path)
    assert caught.value.problems == ['vehicle.mass_kg = 1e+308: must be in [50, 100000] kg']


def test_a_utf16_file_loads_in_the_cli(tmp_path: Path) -> None:
    """The UTF-16 file the node starts from (with its byte-order mark) is read by the CLI."""
    path = tmp_path / 'utf16.yaml'
    path.write_bytes(RWD_TEXT.encode('utf-16'))
    assert load_params(path).vehicle.mass_kg == 1791.69


def test_parse_value_types_a_command_line_value() -> None:
    """`-p name:=value` and `tract param set` values follow the same rules."""
    assert parse_value('0.3') == 0.3
    assert parse_value('3') == 3 and isinstance(parse_value('3'), int)
    assert parse_value('[1.0, 2.0]') == [1.0, 2.0]
    assert parse_value('"0.3"') == '0.3'
    for bad in ('', '[1.0, 2]', '{a: 1}', '[[1.0]]'):
        with pytest.raises(RclYamlError):
            parse_value(bad)


def _libc() -> ctypes.CDLL | None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.strtod.restype = ctypes.c_double
        libc.strtod.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p)]
        libc.strtoll.restype = ctypes.c_longlong
        libc.strtoll.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p), ctypes.c_int]
    except (OSError, AttributeError):
        return None
    return libc


LIBC = _libc()


def _c_value(text: str) -> object:
    """What rcl's get_value gives a plain scalar, calling the C library as rcl does."""
    assert LIBC is not None
    data = text.encode()
    end = ctypes.c_char_p()
    ctypes.set_errno(0)
    integer = LIBC.strtoll(data, ctypes.byref(end), 0)
    if ctypes.get_errno() == 0 and end.value == b'' and data:
        return int(integer)
    ctypes.set_errno(0)
    number = LIBC.strtod(data, ctypes.byref(end))
    if ctypes.get_errno() == 0 and end.value == b'' and data:
        return float(number)
    return text


_NUMBERISH = st.text(alphabet='0123456789+-.eEpPxXabcdfinINFAty_ ()', min_size=1, max_size=14)
_DECIMALS = st.builds(
    lambda mantissa, exponent: f'{mantissa}e{exponent}',
    st.decimals(allow_nan=False, allow_infinity=False, places=None).map(str),
    st.integers(-340, 320))


@pytest.mark.skipif(LIBC is None or sys.platform != 'linux', reason='needs glibc, as rcl here')
@settings(max_examples=1000, deadline=None)
@given(text=st.one_of(_NUMBERISH, _DECIMALS, st.floats().map(repr), st.floats().map(float.hex),
                      st.integers(-2**70, 2**70).map(str), st.integers(-2**70, 2**70).map(hex)))
def test_numbers_follow_the_c_library(text: str) -> None:
    """Integers, then doubles, whole and without ERANGE, as glibc's strtoll and strtod say."""
    text = text.strip(' ')  # libyaml trims plain scalars
    if not text or text in ('y', 'Y', 'n', 'N') or (text.startswith('.')
                                                    and text[1:2].isalpha()):
        return  # bools and YAML's .inf/.nan are rcl's own rules, tested in the table
    ours, theirs = scalar_value(text), _c_value(text)
    assert _same(ours, theirs), (text, ours, theirs)


def mutate(valid: bytes, data: st.DataObject) -> bytes:
    """A parameter file with bytes flipped, inserted, deleted, cut off or repeated."""
    content = bytearray(valid)
    for _ in range(data.draw(st.integers(1, 8), label='mutations')):
        kind = data.draw(st.sampled_from(['flip', 'insert', 'delete', 'cut', 'repeat']))
        position = data.draw(st.integers(0, max(0, len(content) - 1)), label='position')
        if kind == 'flip' and content:
            content[position] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == 'insert':
            content[position:position] = data.draw(st.sampled_from(
                [b'*', b'&', b'[', b']', b'{', b'}', b':', b'-', b'\n', b'  ', b'\x00', b'\xff',
                 b'!!str ', b'---\n', b'?', b'|', b'>', b'"', b"'", b'%YAML 1.1\n', b'@',
                 b'1e999', b'.nan', b'[]', b'ros__parameters:']))
        elif kind == 'delete' and content:
            del content[position:position + data.draw(st.integers(1, 20))]
        elif kind == 'cut':
            del content[position:]
        elif kind == 'repeat':
            content[position:position] = content[position:position + 200] * 50
    return bytes(content)


def read_all(data: bytes) -> None:
    """Everything the CLI reads from a file: parameters, the physics, the estimator settings."""
    flat = parameters_from_bytes(data, source='fuzzed.yaml')
    try:
        params_from_flat(flat, source='fuzzed.yaml')
    finally:
        settings_from_flat(flat, source='fuzzed.yaml')


@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_mutated_files_are_read_or_refused_never_crash(data: st.DataObject) -> None:
    """Fuzz: a mutated parameter file is read, or refused with one-line ParameterFileErrors."""
    mutated = mutate(RWD_TEXT.encode('utf-8'), data)
    try:
        read_all(mutated)
    except ParameterFileError as err:
        assert err.problems and all('\n' not in problem for problem in err.problems)


@settings(max_examples=150, deadline=None)
@given(text=st.text(max_size=200))
def test_any_text_parses_or_is_refused(text: str) -> None:
    """Fuzz: arbitrary text (and its UTF-16) is read or refused with RclYamlError only."""
    for data in (text.encode('utf-8', errors='surrogatepass'), text.encode('utf-16')):
        try:
            parse(data)
        except RclYamlError as err:
            assert '\n' not in str(err)
