# Session 20 (measured, not shipped): the backdrop probe on a 16 x 16 grid instead of 8 x 8,
# set with tools/set_model_options.py on the fill-faded file; val-10 PSNR +0.01 dB (4 of 10 gain).
model:
  decoder:
    backdrop_grid: 16
