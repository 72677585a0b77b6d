# Session 59: session58/ship.yaml with decoder.surface_search.mesh_span 0.03: the colour's surface along a novel ray is
# the nearest crossing of a source view's measured depth taken as a mesh (a bilinear patch on each 2x2 quad of pixels
# whose depths lie within 3 % of each other, none across a silhouette) where the ray crosses one, the search's band
# elsewhere. Chosen on val scenes 40-49, confirmed on 50-69 (models/slotlifter-tabletop.run/session59/, "Session 59" of
# the card); no parameters.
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
      mesh_span: 0.03
    background_free_space_neighbourhood: 2
