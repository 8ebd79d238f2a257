"""Tests of tract_estimator."""
