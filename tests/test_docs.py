"""README.md and docs/ stand alone: every link and file they name is in the repository.

A clone has nothing beside the repository, so no page may point outside it (``../shared``
was such a place) and every relative link and repository path in backticks must exist.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / 'README.md', REPO / 'BENCHMARKS.md', REPO / 'bags' / 'README.md',
         *sorted((REPO / 'docs').glob('*.md'))]
TOP_FOLDERS = ('tract_estimator', 'tests', 'docs', 'bags', 'config', 'examples', 'tools', 'bench',
               'mk', 'msg_defs', 'launch')
_PATH = re.compile(r'`((?:' + '|'.join(TOP_FOLDERS) + r')/[^`\s:()*<>{}]*)`')
_LINK = re.compile(r'\]\(([^)\s]+)\)')


@pytest.mark.parametrize('page', PAGES, ids=lambda page: str(page.relative_to(REPO)))
def test_every_named_file_and_link_exists(page: Path) -> None:
    """Backticked repository paths and relative links resolve inside the repository."""
    text = page.read_text(encoding='utf-8')
    missing = [path for path in _PATH.findall(text)
               if not (REPO / path.rstrip('.,;')).exists()]
    for target in _LINK.findall(text):
        if re.match(r'[a-z]+:', target) or target.startswith('#'):
            continue
        resolved = (page.parent / target.split('#')[0]).resolve()
        if not resolved.exists() or REPO not in resolved.parents:
            missing.append(target)
    assert missing == []
    assert '../shared' not in text
