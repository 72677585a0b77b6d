"""Middleware adapters (in-process, ROS 2, Zenoh, Foxglove, bags), one file each; only that file imports its middleware."""
