"""pickplace: object detection and recognition for a pick-and-place robot."""

__version__ = "0.1.0"
