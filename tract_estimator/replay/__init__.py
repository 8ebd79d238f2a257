"""Bag replay through the runtime estimator, with summaries, CSV files and plots."""

from __future__ import annotations

from tract_estimator.replay.conversions import InputMessage
from tract_estimator.replay.offline import (
    ReplaySettings,
    estimate_stream,
    feed,
    replay_offline,
)
from tract_estimator.replay.summary import ReplaySummary, SummaryAccumulator, WheelLoadError
from tract_estimator.replay.tables import ReplayLog, Table
from tract_estimator.replay.topic_matching import BagTopics, find_topics

__all__ = [
    'BagTopics',
    'InputMessage',
    'ReplayLog',
    'ReplaySettings',
    'ReplaySummary',
    'SummaryAccumulator',
    'Table',
    'WheelLoadError',
    'estimate_stream',
    'feed',
    'find_topics',
    'replay_offline',
]
