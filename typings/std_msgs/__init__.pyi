"""Types of the installed std_msgs."""
