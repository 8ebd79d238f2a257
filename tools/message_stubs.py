"""Write type stubs (``.pyi``) for the ROS message packages the code imports.

rosidl generates message classes without type information, so mypy sees them as ``Any``. This
script introspects the installed classes (their ``SLOT_TYPES`` and constants, what rosidl itself
builds them from) and writes ``typings/<package>/msg/__init__.pyi`` (and ``srv/`` where the
package has services), which ``pyproject.toml`` puts on mypy's path. Field types follow
rosidl's Python mapping: numeric fixed-size arrays are numpy arrays, numeric sequences
``array.array``, other arrays and sequences lists; a setter also takes any sequence.

Run it after a change of ``msg_defs/`` (``make setup`` installs the messages first)::

    .venv/bin/python tools/message_stubs.py

``tests/tools/test_message_stubs.py`` fails while the committed stubs differ from what this
writes.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

PACKAGES = ('builtin_interfaces', 'diagnostic_msgs', 'geometry_msgs', 'rcl_interfaces',
            'rosgraph_msgs', 'sensor_msgs', 'std_msgs', 'tract_estimator_msgs')
"""The message packages imported by tract_estimator, its tests, bench and tools (and
geometry_msgs, whose types sensor_msgs' messages hold)."""

DEFAULT_OUT = Path(__file__).resolve().parents[1] / 'typings'

_BASIC = {
    'boolean': 'bool', 'octet': 'bytes', 'char': 'int', 'float': 'float', 'double': 'float',
    'long double': 'float', 'int8': 'int', 'uint8': 'int', 'int16': 'int', 'uint16': 'int',
    'int32': 'int', 'uint32': 'int', 'int64': 'int', 'uint64': 'int',
}
"""rosidl's basic types as Python types (``char`` is uint8 in ROS 2)."""

_NUMPY = {'float': 'float32', 'double': 'float64', 'int8': 'int8', 'uint8': 'uint8',
          'int16': 'int16', 'uint16': 'uint16', 'int32': 'int32', 'uint32': 'uint32',
          'int64': 'int64', 'uint64': 'uint64'}
"""Numeric element types, which rosidl stores in numpy arrays and ``array.array``."""


def _message_classes(module: ModuleType) -> list[tuple[str, Any]]:
    return [(name, value) for name, value in sorted(vars(module).items())
            if not name.startswith('_') and hasattr(value, 'SLOT_TYPES')]


def _service_classes(module: ModuleType) -> list[tuple[str, Any]]:
    return [(name, value) for name, value in sorted(vars(module).items())
            if not name.startswith('_') and hasattr(value, 'Request')
            and hasattr(value, 'Response')]


class _Types:
    """Turns rosidl slot types into annotations, collecting the imports they need."""

    def __init__(self, package: str, interface: str) -> None:
        self.package, self.interface = package, interface
        self.imports: set[str] = set()

    def element(self, slot: Any) -> str:
        kind = type(slot).__name__
        if kind == 'BasicType':
            return _BASIC[slot.typename]
        if kind in ('UnboundedString', 'BoundedString', 'UnboundedWString', 'BoundedWString'):
            return 'str'
        if kind == 'NamespacedType':
            namespace = '.'.join(slot.namespaces)
            name = str(slot.name)
            if namespace != f'{self.package}.{self.interface}':
                self.imports.add(f'from {namespace} import {name}')
            return name
        raise ValueError(f'unsupported slot type {slot!r}')

    def field(self, slot: Any) -> tuple[str, str]:
        """The getter's type and the setter's for one field."""
        kind = type(slot).__name__
        if kind not in ('Array', 'BoundedSequence', 'UnboundedSequence'):
            value = self.element(slot)
            return value, value
        value_type = slot.value_type
        element = self.element(value_type)
        setter = f'Sequence[{element}]'
        self.imports.add('from collections.abc import Sequence')
        numeric = type(value_type).__name__ == 'BasicType' and value_type.typename in _NUMPY
        if numeric and kind == 'Array':
            self.imports.update({'import numpy', 'import numpy.typing'})
            getter = f'numpy.typing.NDArray[numpy.{_NUMPY[value_type.typename]}]'
            return getter, f'{getter} | {setter}'
        if numeric:
            self.imports.add('import array')
            return f'array.array[{element}]', f'array.array[{element}] | {setter}'
        return f'list[{element}]', setter


def _message_stub(name: str, cls: Any, types: _Types) -> list[str]:
    fields = list(cls.get_fields_and_field_types())
    annotated = [(field, *types.field(slot)) for field, slot in zip(fields, cls.SLOT_TYPES,
                                                                     strict=True)]
    constants = [(key, getattr(cls, key)) for key in sorted(dir(cls))
                 if key.isupper() and key != 'SLOT_TYPES']
    lines = [f'class {name}:']
    for key, value in constants:
        lines.append(f'    {key}: Final = {value!r}')
    if annotated:
        lines.append('    def __init__(')
        lines.append('        self,')
        lines.append('        *,')
        lines += [f'        {field}: {setter} = ...,' for field, _, setter in annotated]
        lines.append('    ) -> None: ...')
    else:
        lines.append('    def __init__(self) -> None: ...')
    lines.append('    @classmethod')
    lines.append('    def get_fields_and_field_types(cls) -> dict[str, str]: ...')
    for field, getter, setter in annotated:
        lines.append('    @property')
        lines.append(f'    def {field}(self) -> {getter}: ...')
        lines.append(f'    @{field}.setter')
        lines.append(f'    def {field}(self, value: {setter}) -> None: ...')
    return lines


def _module_stub(package: str, interface: str, module: ModuleType) -> str:
    types = _Types(package, interface)
    body: list[str] = []
    if interface == 'srv':
        for name, service in _service_classes(module):
            for part in ('Request', 'Response'):
                cls = getattr(service, part, None)
                if cls is not None:
                    body += ['', *_message_stub(f'{name}_{part}', cls, types)]
            parts = [part for part in ('Request', 'Response') if hasattr(service, part)]
            body += ['', f'class {name}:']
            body += [f'    {part}: ClassVar[type[{name}_{part}]]' for part in parts]
    else:
        for name, cls in _message_classes(module):
            body += ['', *_message_stub(name, cls, types)]
    typing_names = [name for name in ('ClassVar', 'Final') if any(
        f': {name}' in line or f'[{name}' in line for line in body)]
    imports = sorted(types.imports)
    if typing_names:
        imports.append(f'from typing import {", ".join(typing_names)}')
    title = f'Types of the installed {package}.{interface}, written by tools/message_stubs.py.'
    header = [f'"""{title}"""', '', *_sorted_imports(imports)]
    return '\n'.join([*header, *body]) + '\n'


def _sorted_imports(imports: list[str]) -> list[str]:
    """The imports as isort groups them: the standard library, then numpy and ROS packages.

    Within a group ``import`` lines come first, then ``from`` lines, one per module.
    """
    standard = ('array', 'collections', 'typing')
    names: dict[str, list[str]] = {}
    plain: set[str] = set()
    for line in imports:
        words = line.split()
        if words[0] == 'import':
            plain.add(words[1])
        else:
            names.setdefault(words[1], []).extend(name.strip(',') for name in words[3:])
    lines: list[str] = []
    for is_standard in (True, False):
        group = [f'import {module}' for module in sorted(plain)
                 if (module.split('.')[0] in standard) is is_standard]
        for module in sorted(names):
            if (module.split('.')[0] in standard) is not is_standard:
                continue
            line = f'from {module} import {", ".join(sorted(set(names[module])))}'
            if len(line) > 99:
                line = '\n'.join([f'from {module} import (',
                                  *(f'    {name},' for name in sorted(set(names[module]))), ')'])
            group.append(line)
        if group:
            lines += [*group, '']
    return lines[:-1]


def stubs() -> Iterator[tuple[Path, str]]:
    """Every stub file, relative to the stub folder, with its text."""
    for package in PACKAGES:
        yield Path(package) / '__init__.pyi', f'"""Types of the installed {package}."""\n'
        for interface in ('msg', 'srv'):
            try:
                module = importlib.import_module(f'{package}.{interface}')
            except ModuleNotFoundError:
                continue
            yield Path(package) / interface / '__init__.pyi', _module_stub(package, interface,
                                                                           module)


def main(argv: list[str] | None = None) -> int:
    """Write the stubs into ``--out`` (``typings/`` of the repository)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=DEFAULT_OUT, help='stub folder')
    arguments = parser.parse_args(argv)
    for relative, text in stubs():
        path = arguments.out / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding='utf-8')
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
