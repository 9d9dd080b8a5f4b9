"""tirdtrack — thermal-infrared + LiDAR-depth person tracking for mobile robots."""

__version__ = "0.1.0"
