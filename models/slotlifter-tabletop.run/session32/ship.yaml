# Session 32: the shipped export, session20/ship.yaml (the node's 32 samples per ray, the unseen fill)
# with measured-depth.yaml's two options; none adds parameters.
model:
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
