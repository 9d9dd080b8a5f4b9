"""The ``tirdtrack`` command line: one module per subcommand; each parses and calls the library."""
