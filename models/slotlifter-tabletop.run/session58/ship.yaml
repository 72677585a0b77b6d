# Session 58: session56/ship.yaml with decoder.surface_source_view_weighting 2 and decoder.surface_source_mean 0.5: at the
# measured surface the colour's share of the source pixels' mean rises from 0.3 to 0.5, and that mean weighs each view
# by exp(2 (c - c_best)), c the cosine between the rendered ray and the view's ray to the point (the view that looks
# along the ray shows the nearest highlight). Chosen on val scenes 40-59, confirmed on 60-79
# (models/slotlifter-tabletop.run/session58/, "Session 58" of the card); no parameters.
model:
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
    surface_colour: true
    backdrop_beyond_measured: 0.05
    surface_source_mean: 0.5
    surface_source_view_weighting: 2.0
    unseen_surface_fill: true
    surface_search:
      tolerance: 0.003
      step: 0.0025
      depth_edge: 0.1
      refine: true
    background_free_space_neighbourhood: 2
