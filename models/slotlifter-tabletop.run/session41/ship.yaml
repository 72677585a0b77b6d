# Session 41: session40/ship.yaml with 0.3 of the colour at the measured surface (surface_colour's rays) taken from
# the plain mean of the source pixels that see it (decoder.surface_source_mean; chosen on val scenes 40-59,
# models/slotlifter-tabletop.run/session41/mean-colour-val40-59.txt); no parameters.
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
