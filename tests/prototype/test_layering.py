"""The in-process loop needs no ROS: rclpy is loaded only for ``--live``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from .runs import REPO_ROOT

_SCRIPT = """
import sys
from pathlib import Path
from tract_estimator.cli.main import main
code = main(['prototype', '--scenario', 'rwd_wet', '--controller', 'cap+slip',
             '--duration', '0.2', '--no-plot', '--out-dir', sys.argv[1]])
assert code == 0, code
loaded = sorted(name for name in sys.modules if name.split('.')[0] in ('rclpy', 'rosgraph_msgs'))
assert not loaded, loaded
"""


def test_in_process_prototype_does_not_import_rclpy(tmp_path: Path) -> None:
    """A whole in-process ``tract prototype`` run leaves rclpy unimported."""
    result = subprocess.run([sys.executable, '-c', _SCRIPT, str(tmp_path)], cwd=REPO_ROOT,
                            capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
