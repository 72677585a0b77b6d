# Session 33: session32/ship.yaml (the node's 32 samples per ray, the unseen fill, the two measured-depth
# margins) with 7 slot-attention iterations instead of the 3 it was trained with; none adds parameters.
# 7 was chosen on val-10 among 3, 5, 7, 10 and 14; the first 17 test scenes lost FG-ARI with it, so it was
# not shipped (session33/eval-val10-iterations.md).
model:
  slot_attention:
    iterations: 7
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
