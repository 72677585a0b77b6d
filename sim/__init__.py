"""The simulated camera rig: tabletop scenes, a ray-casting renderer, data sets and a live rig."""
