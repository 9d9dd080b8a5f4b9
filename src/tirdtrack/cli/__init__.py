"""The ``tirdtrack`` command line: one subcommand per module, each parsing and calling the library."""
