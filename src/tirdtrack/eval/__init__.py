"""tirdtrack.eval."""
