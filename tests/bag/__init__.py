"""Tests of tract_estimator.bag."""
