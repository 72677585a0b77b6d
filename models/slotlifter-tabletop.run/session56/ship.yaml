# Session 56: session43/ship.yaml with decoder.background_free_space_neighbourhood 2: on the rays the model renders as the
# background slot, the colour's search for the measured surface takes a point as empty when some view measured a surface
# behind it on all of the 2x2 pixels a bilinear read takes at its projection, not on a pixel and more either side (3x3,
# read bilinearly): the halo beside an object's silhouette is carved, and a ray passing the object finds the table behind
# it. Chosen on val scenes 40-59 (models/slotlifter-tabletop.run/session56/, "Session 56" of the card); no parameters.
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
    background_free_space_neighbourhood: 2
