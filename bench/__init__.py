"""Benchmarks of tract_estimator, each figure a ratio against a baseline measured in the same run.

``python -m bench`` (what ``make bench`` runs) prints one Markdown table; see BENCHMARKS.md.
"""

from __future__ import annotations
