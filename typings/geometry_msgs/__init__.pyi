"""Types of the installed geometry_msgs."""
