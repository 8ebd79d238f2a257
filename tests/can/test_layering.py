"""The CAN layer and ``tract import-can`` need no ROS."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

BLOCKER = textwrap.dedent('''
    import importlib.abc, sys

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split('.')[0] in {'rclpy', 'rosidl_runtime_py', 'tract_estimator_msgs',
                                      'std_msgs', 'builtin_interfaces', 'diagnostic_msgs'}:
                raise ImportError(f'{name} is blocked for this test')
            return None

    sys.meta_path.insert(0, Block())
    import tract_estimator.can, tract_estimator.cli.import_can
    loaded = sorted(name for name in sys.modules if name.split('.')[0] == 'rclpy')
    print('rclpy modules:', loaded)
''')


def test_can_layer_imports_without_rclpy() -> None:
    """tract_estimator.can and the import-can subcommand load with rclpy unavailable."""
    result = subprocess.run([sys.executable, '-c', BLOCKER], cwd=ROOT, capture_output=True,
                            text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    assert 'rclpy modules: []' in result.stdout
