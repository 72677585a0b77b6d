"""slotlifter_node: calibrated multi-camera frame sets in, per-object masks and 3D clouds out."""

__version__ = "0.1.0"
