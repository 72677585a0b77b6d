# Stage 6 (sessions 16-17): stage 4's recipe (session14/blend-novel.yaml) from the shipped stage 5
# file, trained at 64 samples per ray, the number its evaluation uses. Only the colour path
# trains, so segmentation stays as shipped. Step 1000 ships (best val-6 PSNR of 500 / 1000 / 1500;
# stopped at step 1644), exported with session17/ship-32.yaml.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
  sampling:
    num_points: 64
train:
  lr: 5.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 3000
  val_every: 500
  val_scenes: 6
  checkpoint_every: 500
  keep_checkpoints: 8
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  ray_views: novel
  trainable: [decoder.colour_blending, decoder.slot_to_point, decoder.lifted_to_colour, decoder.colour_mlp]
