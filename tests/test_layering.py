"""The packages of tract_estimator import one way only, and the lower ones never import ROS.

Every import statement of every module counts, wherever it stands: at the top, inside a
function (the lazy imports of rclpy and matplotlib), or under ``if TYPE_CHECKING:``. The layers,
lowest first (:data:`LAYERS`), with what each may import beside the layers below it:

1. ``core``: the physics.
2. ``runtime``: the per-message estimator.
3. ``config`` and ``messages``, siblings: neither imports the other.
4. ``bag``: MCAP files (it uses the message definitions).
5. ``can``: CAN logs into bags; no ROS. The CAN bridge node lives in ``ros/`` and
   may use it, hence its own layer below ``ros``.
6. ``ros``, ``sim`` and ``player``: the node; the simulator; the live player. Siblings, except
   that the player may use the node's QoS and message conversions (``ros.qos``,
   ``ros.conversions``): it is the other end of the same topics. ``ros`` imports neither
   ``sim`` nor ``player``, and ``sim`` imports neither ``ros`` nor ``player``.
7. ``replay`` and ``prototype``, siblings. The prototype uses the simulator and the live
   player, not the replay: it records its own bags (``sim.record``), so neither imports the
   other.
8. ``fleet`` (being added): many replays at once, above ``replay``.
9. ``cli``: the ``tract`` command, over everything.

A package not listed fails :func:`test_every_package_has_a_layer`: put it where it belongs,
with a line above saying why. The top-level ``tract_estimator`` module (the version) may be
imported by all and imports nothing of its own but :data:`TOP_LEVEL_MODULES`, which every
layer may import and which import nothing of the package: ``compiled`` decides at package
import whether the mypyc build runs, and its ``register_pickling`` ends each compiled module.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'tract_estimator'

LAYERS: tuple[frozenset[str], ...] = (
    frozenset({'core'}),
    frozenset({'runtime'}),
    frozenset({'config', 'messages'}),
    frozenset({'bag'}),
    frozenset({'can'}),
    frozenset({'ros', 'sim', 'player'}),
    frozenset({'replay', 'prototype'}),
    frozenset({'fleet'}),
    frozenset({'cli'}),
)
"""The packages of each layer, lowest first; see the module's notes."""

SIBLING_IMPORTS: dict[tuple[str, str], tuple[str, ...]] = {
    ('player', 'ros'): ('tract_estimator.ros.qos', 'tract_estimator.ros.conversions'),
}
"""Imports allowed within a layer: (importer, imported) -> the modules it may import."""

SUBMODULES = frozenset(path.stem for path in PACKAGE.iterdir()
                       if path.suffix == '.py' or (path / '__init__.py').exists())
"""The modules and subpackages directly in the package (``from tract_estimator import x``)."""

TOP_LEVEL_MODULES = frozenset({'compiled'})
"""Modules beside the package's ``__init__``, below every layer (see the module's notes)."""

ROS_FREE = ('core', 'runtime', 'config', 'messages', 'bag', 'can')
"""Packages that must work without ROS installed: no import of a ROS package anywhere."""

ROS_PACKAGES = frozenset({
    'rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'rosbag2_py', 'tract_estimator_msgs',
    'std_msgs', 'builtin_interfaces', 'rosgraph_msgs', 'diagnostic_msgs', 'rcl_interfaces',
    'sensor_msgs', 'geometry_msgs',
})
"""Top-level names of the ROS 2 Python packages (rclpy and generated message packages)."""


def _layer_of(package: str) -> int:
    for index, layer in enumerate(LAYERS):
        if package in layer:
            return index
    raise KeyError(package)


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every module ``path`` imports (line, absolute name), relative imports resolved."""
    module = _module_name(path)
    package = module if path.name == '__init__.py' else module.rpartition('.')[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit('.', node.level - 1)[0] if node.level > 1 else package
                name = f'{base}.{node.module}' if node.module else base
            else:
                name = node.module or ''
            if name.startswith('tract_estimator.') and name.count('.') == 1:
                # `from tract_estimator.ros import qos` imports tract_estimator.ros.qos.
                found += [(node.lineno, f'{name}.{alias.name}') for alias in node.names]
            elif name == 'tract_estimator':
                # `from tract_estimator import compiled` imports a module, `__version__` not.
                found += [(node.lineno, f'{name}.{alias.name}' if alias.name in SUBMODULES
                           else name) for alias in node.names]
            else:
                found.append((node.lineno, name))
    return found


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob('*.py'))


def _package_of(module: str) -> str | None:
    """The subpackage of ``tract_estimator.<package>...``; None for the top-level module."""
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else None


def layering_violations(paths: list[Path]) -> list[str]:
    """One line per import in ``paths`` that goes up a layer or sideways without leave."""
    problems = []
    for path in paths:
        importer = _package_of(_module_name(path))
        for line, name in _imports(path):
            if not name.startswith('tract_estimator.'):
                continue
            imported = _package_of(name)
            where = f'{path.relative_to(ROOT)}:{line} imports {name}'
            if importer in TOP_LEVEL_MODULES:
                problems.append(f'{where}: {importer} imports nothing of the package')
                continue
            if imported in TOP_LEVEL_MODULES:
                continue
            if importer is None:
                problems.append(f'{where}: the top-level module imports no subpackage')
                continue
            if imported is None or imported == importer:
                continue
            mine, theirs = _layer_of(importer), _layer_of(imported)
            if theirs > mine:
                problems.append(f'{where}: {imported} is a layer above {importer}')
            elif theirs == mine:
                allowed = SIBLING_IMPORTS.get((importer, imported), ())
                if not any(name == ok or name.startswith(f'{ok}.') for ok in allowed):
                    problems.append(f'{where}: {imported} and {importer} are siblings')
    return problems


def test_every_package_has_a_layer() -> None:
    """Each subpackage of tract_estimator is in exactly one layer."""
    packages = {path.name for path in PACKAGE.iterdir() if (path / '__init__.py').exists()}
    listed = [package for layer in LAYERS for package in layer]
    assert len(listed) == len(set(listed))
    assert packages - set(listed) == set(), 'give the new package a layer in LAYERS'


def test_no_module_imports_a_layer_above_its_own() -> None:
    """Every import of every module points down the layers (or to an allowed sibling)."""
    assert layering_violations(_modules()) == []


def test_the_ros_free_layers_import_no_ros_package() -> None:
    """core, runtime, config, messages, bag (and can) import no rclpy or message package."""
    problems = []
    for path in _modules():
        if _package_of(_module_name(path)) not in ROS_FREE:
            continue
        problems += [f'{path.relative_to(ROOT)}:{line} imports {name}'
                     for line, name in _imports(path) if name.split('.')[0] in ROS_PACKAGES]
    assert problems == []


@pytest.mark.parametrize(('module', 'source', 'complaint'), [
    ('core/model.py', 'from tract_estimator.runtime import Estimator\n',
     'runtime is a layer above core'),
    ('runtime/x.py', 'from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n'
     '    from tract_estimator.bag.mcap_bag import BagReader\n', 'bag is a layer above runtime'),
    ('config/x.py', 'def f():\n    import tract_estimator.messages.cdr\n',
     'messages and config are siblings'),
    ('sim/x.py', 'from tract_estimator.player import lockstep\n',
     'player and sim are siblings'),
    ('ros/x.py', 'from tract_estimator.player.errors import LiveRunError\n',
     'player and ros are siblings'),
    ('player/x.py', 'from tract_estimator.ros.node import main\n', 'ros and player are siblings'),
    ('prototype/x.py', 'from ..replay import live\n', 'replay and prototype are siblings'),
    ('bag/x.py', 'from ..cli.main import main\n', 'cli is a layer above bag'),
    ('__init__.py', 'from tract_estimator import core\n', 'top-level module imports no'),
    ('compiled.py', 'from tract_estimator.core import params\n', 'compiled imports nothing'),
])
def test_a_wrong_import_is_found(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, module: str,
                                 source: str, complaint: str) -> None:
    """An upward, sideways, lazy or TYPE_CHECKING-only import in a lower layer is reported."""
    monkeypatch.setattr(sys.modules[__name__], 'ROOT', tmp_path)
    path = tmp_path / 'tract_estimator' / module
    path.parent.mkdir(parents=True)
    path.write_text(source, encoding='utf-8')
    [problem] = layering_violations([path])
    assert complaint in problem


def test_the_players_use_of_the_node_modules_is_allowed(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """The player may import ros.qos and ros.conversions, in any form."""
    monkeypatch.setattr(sys.modules[__name__], 'ROOT', tmp_path)
    path = tmp_path / 'tract_estimator' / 'player' / 'x.py'
    path.parent.mkdir(parents=True)
    path.write_text('from tract_estimator.ros.qos import INPUT_QOS\n'
                    'from tract_estimator.ros import conversions\n'
                    'import tract_estimator.ros.conversions\n', encoding='utf-8')
    assert layering_violations([path]) == []


BLOCKER = textwrap.dedent('''
    import importlib, importlib.abc, pkgutil, sys

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split('.')[0] in BLOCKED:
                raise ImportError(f'{name} is blocked for this test')
            return None

    BLOCKED = set(sys.argv[1].split(','))
    sys.meta_path.insert(0, Block())
    imported = []
    for package in sys.argv[2].split(','):
        try:
            root = importlib.import_module(f'tract_estimator.{package}')
        except ModuleNotFoundError:
            continue  # a layer being added (can) that this checkout does not have yet
        imported.append(root.__name__)
        for info in pkgutil.walk_packages(root.__path__, f'{root.__name__}.'):
            importlib.import_module(info.name)
            imported.append(info.name)
    for command in ('limits', 'import_can'):  # `tract limits` and `tract import-can` neither
        importlib.import_module(f'tract_estimator.cli.{command}')
    print('\\n'.join(imported))
''')


def test_the_ros_free_layers_import_with_ros_unavailable() -> None:
    """Every module of the ROS-free layers, tract limits and tract import-can: ROS blocked."""
    result = subprocess.run(
        [sys.executable, '-c', BLOCKER, ','.join(sorted(ROS_PACKAGES)), ','.join(ROS_FREE)],
        cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    expected = {_module_name(path) for path in _modules()
                if _package_of(_module_name(path)) in ROS_FREE}
    assert set(result.stdout.split()) == expected
