"""Tests of tract_estimator.player."""
