"""tirdtrack.convert."""
