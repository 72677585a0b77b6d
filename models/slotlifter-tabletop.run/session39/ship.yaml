# Session 39: session32/ship.yaml (the node's 32 samples per ray, the unseen fill, the measured-depth
# carving and occlusion) with the colour read at the measured surface in evaluation; none adds parameters.
model:
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
    surface_colour: true
