"""tirdtrack.train."""
