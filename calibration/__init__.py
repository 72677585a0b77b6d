"""Rig calibration (ChArUco), rig files and live camera sources."""
