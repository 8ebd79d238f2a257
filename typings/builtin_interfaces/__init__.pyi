"""Types of the installed builtin_interfaces."""
