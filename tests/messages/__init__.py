"""Tests of tract_estimator.messages."""
