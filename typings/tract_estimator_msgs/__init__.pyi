"""Types of the installed tract_estimator_msgs."""
