# Session 19: decoder.unseen_fill (no parameters) on the shipped stage 6 file, set with
# tools/set_model_options.py; the weights stay bit for bit.
model:
  decoder:
    unseen_fill: true
