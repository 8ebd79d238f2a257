"""Types of the installed rcl_interfaces."""
