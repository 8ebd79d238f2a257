"""The core, the I/O layer and the runtime estimator import with rclpy unavailable."""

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
                                      'std_msgs', 'builtin_interfaces'}:
                raise ImportError(f'{name} is blocked for this test')
            return None

    sys.meta_path.insert(0, Block())
    import tract_estimator.core, tract_estimator.config.params_file, tract_estimator.runtime
    import tract_estimator.config.estimator_settings
    import tract_estimator.cli.limits
    loaded = sorted(name for name in sys.modules if name.split('.')[0] == 'rclpy')
    print('rclpy modules:', loaded)
''')


def test_core_imports_without_rclpy() -> None:
    """No module of the core, io or runtime layers needs rclpy."""
    result = subprocess.run([sys.executable, '-c', BLOCKER], cwd=ROOT, capture_output=True,
                            text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    assert 'rclpy modules: []' in result.stdout
