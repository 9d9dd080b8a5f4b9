"""tirdtrack.models."""
