"""tirdtrack.config."""
