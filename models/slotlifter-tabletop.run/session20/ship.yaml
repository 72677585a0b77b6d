# Session 20: the shipped export of stage 6 (session16/colour-p64.yaml, step 1000) with
# tools/set_model_options.py --half: the node's 32 samples per ray (as session17/ship-32.yaml;
# `slotlifter eval --points-per-ray 64` renders as trained) and decoder.unseen_fill (session 19,
# faded out near the far bound in session 20), which adds no parameters.
model:
  sampling:
    num_points: 32
  decoder:
    unseen_fill: true
