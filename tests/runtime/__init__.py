"""Tests of tract_estimator.runtime."""
