checkpoint: models/slotlifter-tabletop.pt
step: 7500
data: data/tabletop-64
split: train
refinement:
  position_sigma: 3.0
  colour_sigma: 0.07
  weight: 3.0
  iterations: 5
