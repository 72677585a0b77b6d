"""The simulated camera rig: tabletop scenes, a ray-casting renderer, data sets and a live rig.

Modules, in data-flow order:
    config      settings dataclasses (scenes, rig jitter, novel views, rendering, generation)
    rigs        the simulated rigs' calibration files (`python -m slotlifter_sim.rigs`)
    scenes      a tabletop scene from a seed (table plane + objects, no interpenetration)
    renderer    Embree ray casting: RGB, metric z-depth, instance ids; textured planes
    rig_jitter  per-scene rig randomisation and novel views
    generate    data sets in the shared format (`slotlifter sim generate`), `rerender`
    live        a live rig: a stream of FrameSets with scripted scene changes, truth apart
    preview     PNG montages (`slotlifter sim preview`)
This package imports slotlifter_node, never the reverse.
"""
