# Session 60 (a candidate, not shipped): session59/ship.yaml with decoder.surface_source_mean 0.7 (0.5 since session 58): with the colour's surface
# taken where a novel ray crosses a source view's depth mesh (session 59, either side since session 60), the found
# surface is more often the true one, and copying more of the source pixels there pays. Chosen on val scenes 40-49
# (+0.039 dB, 8 of 10 scenes), confirmed on 50-59 (+0.027, 8 of 10) by session60/score_mix.py
# (models/slotlifter-tabletop.run/session60/, "Session 60" of the card); no new parameters.
model:
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
    surface_colour: true
    backdrop_beyond_measured: 0.05
    surface_source_mean: 0.7
    surface_source_view_weighting: 2.0
    unseen_surface_fill: true
    surface_search:
      tolerance: 0.003
      step: 0.0025
      depth_edge: 0.1
      refine: true
      mesh_span: 0.03
    background_free_space_neighbourhood: 2
