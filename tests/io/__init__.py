"""Tests of tract_estimator.io."""
