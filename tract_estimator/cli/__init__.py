"""The ``tract`` command: one entry point, one module per subcommand."""
