"""Types of the installed rosgraph_msgs."""
