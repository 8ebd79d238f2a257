"""tools/message_stubs.py: the committed message stubs are what the installed classes give."""

from __future__ import annotations

from pathlib import Path

import numpy
from std_msgs.msg import Header
from tract_estimator_msgs.msg import GearState, TractionState

from tools.message_stubs import DEFAULT_OUT, PACKAGES, stubs


def test_the_committed_stubs_are_current() -> None:
    """typings/ holds exactly the generated stubs; after a .msg change, rerun the tool."""
    generated = dict(stubs())
    committed = {path.relative_to(DEFAULT_OUT): path.read_text(encoding='utf-8')
                 for path in DEFAULT_OUT.rglob('*.pyi')}
    assert sorted(committed) == sorted(generated), 'run .venv/bin/python tools/message_stubs.py'
    for relative, text in generated.items():
        assert committed[relative] == text, f'{relative}: run .venv/bin/python ' \
                                            'tools/message_stubs.py'


def test_every_package_the_code_imports_has_stubs() -> None:
    """Each ROS message package imported anywhere in the repository is one of PACKAGES."""
    root = Path(__file__).resolve().parents[2]
    imported = set()
    for folder in ('tract_estimator', 'tests', 'bench', 'tools', 'examples'):
        for path in (root / folder).rglob('*.py'):
            for line in path.read_text(encoding='utf-8').splitlines():
                words = line.split()
                if len(words) >= 2 and words[0] in ('from', 'import'):
                    module = words[1].split('.')
                    if len(module) >= 2 and module[1] in ('msg', 'srv'):
                        imported.add(module[0])
    assert imported <= set(PACKAGES)


def test_the_stubs_follow_rosidls_python_types() -> None:
    """A fixed numeric array is a numpy array, a constant a class attribute, a field typed."""
    text = dict(stubs())[Path('tract_estimator_msgs/msg/__init__.pyi')]
    assert 'def slip_ratio(self) -> numpy.typing.NDArray[numpy.float64]: ...' in text
    assert isinstance(TractionState().slip_ratio, numpy.ndarray)
    assert '    NEUTRAL: Final = 0\n' in text and GearState.NEUTRAL == 0
    assert 'def header(self) -> Header: ...' in text and isinstance(GearState().header, Header)
