# Stage 6 (session 17): the colour-path run at 64 samples per ray (session16/colour-p64.yaml,
# step 1000) exported for shipping with tools/set_model_options.py --half. The node renders 32
# samples per ray (its time budget); `slotlifter eval --points-per-ray 64` renders as trained.
model:
  sampling:
    num_points: 32
