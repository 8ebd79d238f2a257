"""``make demo`` (tools/demo_messages.py) delivers and prints all six messages."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.msgs.interface_table import TOPICS

DEMO = Path(__file__).resolve().parents[2] / 'tools' / 'demo_messages.py'


def test_demo_prints_every_message(ros_env: dict[str, str], ros_domain_id: int) -> None:
    """The demo, run as a program in this test's ROS domain, receives each topic once."""
    result = subprocess.run(
        [sys.executable, str(DEMO)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )

    assert result.returncode == 0, result.stderr
    assert f'ROS_DOMAIN_ID {ros_domain_id}' in result.stdout
    for topic in TOPICS:
        assert f'\n{topic.name}  (tract_estimator_msgs/msg/{topic.message}, ' in result.stdout
    assert 'slip_ratio: [0.0, 0.0, 0.0112, 0.0112]' in result.stdout
    assert result.stdout.rstrip().endswith('Received 6 of 6 messages.')
