"""Tests of tract_estimator, laid out like the package they test."""
