"""tirdtrack.track."""
