# Session 61: the shipped file with the colour's evaluation options off (surface_colour and what builds on it), for
# segmentation trials only: depth, opacity and slot probabilities do not read them, and rendering skips the colour's
# surface search. Not a shipping export.
model:
  decoder:
    surface_colour: false
    backdrop_beyond_measured: null
    surface_source_mean: null
    surface_source_view_weighting: 0.0
    unseen_surface_fill: false
