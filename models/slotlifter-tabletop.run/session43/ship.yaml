# Session 43: session42/ship.yaml with decoder.unseen_surface_fill: a novel ray whose measured surface the search does not
# find, that the backdrop rule does not paint, and whose rendered surface no source view sees renders the unseen fill's
# colour (the source views' colour of the background slot). Chosen on val scenes 60-69
# (models/slotlifter-tabletop.run/session43/unseen-surface-fill-val60-69.txt); no parameters.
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
    unseen_surface_fill: true
    surface_search:
      tolerance: 0.003
      step: 0.0025
      depth_edge: 0.1
      refine: true
