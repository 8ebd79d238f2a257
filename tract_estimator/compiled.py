"""The hot path compiled with mypyc, and the switch back to the Python source.

``make setup`` compiles the modules of :data:`COMPILED_MODULES` with mypyc (``mypy``'s
compiler: the same typed source, no second implementation) into extension modules beside
their ``.py`` files, and writes :data:`MANIFEST_NAME` with the SHA-256 of each source it
compiled. Python imports an extension module in preference to the source of the same name, so
the compiled build is used whenever it is there and current; the package stays plain Python
wherever it is not (``colcon build``, an install without a compiler, another Python version).

The compiled modules call each other directly in C, so they are used all together or not at
all: when ``TRACT_ESTIMATOR_PURE_PYTHON=1`` is set, or when any of their sources differs from
what was compiled (an edit since the last ``make setup``), :func:`install` makes every one of
them import from its ``.py`` file instead, and :func:`build_status` says why.

Classes built once per sample are dataclasses with a written-out ``__init__`` and ``Final``
fields: mypyc compiles the methods a class spells out, while a dataclass's generated
``__init__`` stays interpreted (about 0.4 us per frozen instance against 30 ns compiled).
``Final`` keeps them immutable to mypy, as ``frozen=True`` did at run time.

Native classes have no ``__dict__`` and cannot be made without their ``__init__`` arguments,
so pickle's and copy's default reduction fails for them; :func:`register_pickling`, called at
the end of each compiled module, reduces its dataclasses to ``(class, field values)`` in
either build (settings, records and states can be sent to worker processes).

Compiled and interpreted builds give the same bytes (the same IEEE doubles and libm calls);
``tests/test_compiled.py`` replays every committed bag with both and compares the output bags.
"""

from __future__ import annotations

import copyreg
import dataclasses
import hashlib
import importlib
import importlib.machinery
import importlib.util
import json
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

PURE_PYTHON_ENV = 'TRACT_ESTIMATOR_PURE_PYTHON'
"""Environment variable: ``1`` imports the compiled modules from their Python source."""

MANIFEST_NAME = 'compiled.json'
"""The build's record beside this file: compiled module -> SHA-256 of its source."""

GROUP_NAME = 'tract_estimator.compiled'
"""mypyc's group: the shared library is ``tract_estimator/compiled__mypyc.*.so``."""

COMPILED_MODULES: tuple[str, ...] = (
    'tract_estimator.bag.mcap_bag',
    'tract_estimator.bag.mcap_format',
    'tract_estimator.bag.mcap_reader',
    'tract_estimator.bag.mcap_writer',
    'tract_estimator.core.cap',
    'tract_estimator.core.drive',
    'tract_estimator.core.driveline',
    'tract_estimator.core.estimate',
    'tract_estimator.core.friction',
    'tract_estimator.core.limits',
    'tract_estimator.core.loads',
    'tract_estimator.core.model',
    'tract_estimator.core.observer',
    'tract_estimator.core.pitch',
    'tract_estimator.core.slip',
    'tract_estimator.messages.cdr',
    'tract_estimator.messages.layouts',
    'tract_estimator.messages.outputs',
    'tract_estimator.replay.conversions',
    'tract_estimator.replay.offline',
    'tract_estimator.replay.summary',
    'tract_estimator.ros.raw_path',
    'tract_estimator.runtime.estimator',
    'tract_estimator.runtime.finite',
    'tract_estimator.runtime.outputs',
    'tract_estimator.runtime.timing',
)
"""What mypyc compiles: the per-sample path of the estimator and of offline replay (the MCAP
reader and writer included)."""

PACKAGE_DIR = Path(__file__).resolve().parent


def source_path(module: str) -> Path:
    """The ``.py`` file of a module of this package."""
    parts = module.split('.')
    return PACKAGE_DIR.joinpath(*parts[1:]).with_suffix('.py')


def source_digest(module: str) -> str:
    """SHA-256 of a module's source, hex."""
    return hashlib.sha256(source_path(module).read_bytes()).hexdigest()


def read_manifest() -> dict[str, str] | None:
    """The last build's module -> source digest; None when there is no (readable) build."""
    try:
        document = json.loads((PACKAGE_DIR / MANIFEST_NAME).read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    modules = document.get('modules') if isinstance(document, dict) else None
    if not isinstance(modules, dict):
        return None
    return {str(name): str(digest) for name, digest in modules.items()}


def extension_path(module: str) -> Path:
    """Where the build puts a module's extension for this interpreter."""
    source = source_path(module)
    return source.with_name(source.stem + importlib.machinery.EXTENSION_SUFFIXES[0])


def stale_modules(manifest: dict[str, str]) -> list[str]:
    """The modules whose source is not what the build compiled (or that it did not compile)."""
    stale = []
    for module in COMPILED_MODULES:
        try:
            current = source_digest(module)
        except OSError:
            current = ''
        if manifest.get(module) != current:
            stale.append(module)
    return stale


class _SourceFinder:
    """Finds the listed modules as their ``.py`` source, never as an extension module.

    A meta path finder (``importlib.abc.MetaPathFinder`` by protocol: importing that module
    would add ~8 ms to every start of the package).
    """

    def __init__(self, modules: Sequence[str]) -> None:
        self._modules = frozenset(modules)

    def find_spec(self, fullname: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in self._modules:
            return None
        source = source_path(fullname)
        loader = importlib.machinery.SourceFileLoader(fullname, str(source))
        return importlib.util.spec_from_file_location(fullname, source, loader=loader)


_reason = ''
"""Why the compiled build is not used ('' when it is, or before :func:`install`)."""


def install() -> None:
    """Import the compiled modules from source when asked to, or when the build is stale.

    Called once by the package's ``__init__``, before any of them is imported.
    """
    global _reason
    group = PACKAGE_DIR / (GROUP_NAME.rsplit('.', 1)[1] + '__mypyc'
                           + importlib.machinery.EXTENSION_SUFFIXES[0])
    built = [extension_path(module).is_file() for module in COMPILED_MODULES]
    built.append(group.is_file())
    if not any(built):
        _reason = 'not built for this interpreter; make setup builds it'
        return
    manifest = read_manifest()
    stale = [] if manifest is None else stale_modules(manifest)
    if os.environ.get(PURE_PYTHON_ENV, '') not in ('', '0'):
        _reason = f'{PURE_PYTHON_ENV}={os.environ[PURE_PYTHON_ENV]}'
    elif manifest is None or not all(built):
        _reason = 'incomplete build; make setup rebuilds it'
    elif stale:
        _reason = f'{stale[0]} changed since the build; make setup rebuilds it'
    else:
        return
    sys.meta_path.insert(0, _SourceFinder(COMPILED_MODULES))


def is_compiled(module: ModuleType) -> bool:
    """Whether ``module`` was loaded from an extension module."""
    return any(str(module.__file__ or '').endswith(suffix)
               for suffix in importlib.machinery.EXTENSION_SUFFIXES)


def build_status() -> str:
    """``mypyc (N modules)``, or ``pure Python (why)``: what this process runs."""
    loaded = [importlib.import_module(module) for module in COMPILED_MODULES]
    compiled = sum(is_compiled(module) for module in loaded)
    if compiled == len(loaded):
        return f'mypyc ({compiled} modules)'
    if compiled:
        return f'mixed ({compiled} of {len(loaded)} modules compiled)'
    return f'pure Python ({_reason or "no extension modules for this interpreter"})'


def _reduce_dataclass(instance: Any) -> tuple[type, tuple[Any, ...]]:
    """``(class, field values)``: the instance is rebuilt by its ``__init__``."""
    return type(instance), tuple(getattr(instance, field.name)
                                 for field in dataclasses.fields(instance))


def register_pickling(namespace: Mapping[str, object]) -> list[type]:
    """Let pickle and copy rebuild the dataclasses a module defines; the classes registered.

    Call it as ``register_pickling(globals())`` at the end of a compiled module. Only
    dataclasses whose fields are all ``__init__`` arguments can be rebuilt so (not the
    ``Estimator``, whose state fields are not); the others are left as they are.
    """
    registered = []
    for value in namespace.values():
        if (isinstance(value, type) and value.__module__ == namespace.get('__name__')
                and dataclasses.is_dataclass(value)
                and all(field.init for field in dataclasses.fields(value))):
            copyreg.pickle(value, _reduce_dataclass)
            registered.append(value)
    return registered
