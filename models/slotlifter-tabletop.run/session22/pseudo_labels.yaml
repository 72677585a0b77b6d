checkpoint: models/slotlifter-tabletop.pt
step: 1000
data: data/tabletop-64
split: train
refinement:
  position_sigma: 3.0
  colour_sigma: 0.07
  weight: 3.0
  iterations: 5
  source_tolerance: 0.4
