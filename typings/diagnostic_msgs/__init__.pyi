"""Types of the installed diagnostic_msgs."""
