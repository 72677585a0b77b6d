"""Cameras, rays, rig files and the world <-> model-unit mapping."""
