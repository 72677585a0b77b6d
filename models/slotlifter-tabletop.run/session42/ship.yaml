# Session 42: session41/ship.yaml with the measured-surface search of surface_colour, surface_source_mean and
# backdrop_beyond_measured refined (decoder.surface_search): the found point moved between its neighbours to where the
# mismatch would be zero, a silhouette's depth read from the nearest pixel (depth_edge 0.1), and a tolerance and step
# 5x finer than the mask search's (0.003 / 0.0025; the simulator's depth has no noise: a real sensor's needs its own).
# Chosen on val scenes 40-59 (models/slotlifter-tabletop.run/session42/*val*.txt); no parameters.
model:
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
    surface_colour: true
    backdrop_beyond_measured: 0.05
    surface_source_mean: 0.3
    surface_search:
      tolerance: 0.003
      step: 0.0025
      depth_edge: 0.1
      refine: true
