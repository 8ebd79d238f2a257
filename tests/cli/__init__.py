"""Tests of tract_estimator.cli."""
