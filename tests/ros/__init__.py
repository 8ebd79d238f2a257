"""Tests of tract_estimator.ros over real rclpy."""
