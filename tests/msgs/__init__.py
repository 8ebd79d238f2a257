"""Tests of the interface package tract_estimator_msgs."""
