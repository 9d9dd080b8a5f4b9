"""tirdtrack.data."""
