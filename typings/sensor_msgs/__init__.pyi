"""Types of the installed sensor_msgs."""
