"""Tests of tract_estimator.config."""
