"""Tests of tract_estimator.core."""
