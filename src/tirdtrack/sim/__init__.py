"""tirdtrack.sim."""
