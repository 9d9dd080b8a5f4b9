"""tirdtrack.io."""
