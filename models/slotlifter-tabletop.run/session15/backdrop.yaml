# Stage 5 (session 15): no training. The backdrop (decoder.backdrop_grid, no parameters) set on
# stage 4's weights with tools/set_model_options.py; the weights are stage 4's step 3500, unchanged.
model:
  decoder:
    backdrop_grid: 8
