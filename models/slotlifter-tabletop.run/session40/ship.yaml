# Session 40: session39/ship.yaml with the backdrop's probe colour painted, in evaluation, on the rays whose
# rendered surface lies 0.05 model units (1.5 cm) past the box of every measured point with no measured surface
# near it (chosen on val scenes 40-59, models/slotlifter-tabletop.run/session40/margin-val40-59.txt); no parameters.
model:
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
    surface_colour: true
    backdrop_beyond_measured: 0.05
