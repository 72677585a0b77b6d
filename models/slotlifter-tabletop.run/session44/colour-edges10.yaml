# Session 44: session37/colour-objrays.yaml (the colour path alone, 64 samples, the measured-depth options on; the
# partition frozen) for 250 steps, as stage 9's colour run, on edges10-ft's step 1500, whose density changed.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
    free_space_margin: 0.1
    occlusion_margin: 0.3
  sampling:
    num_points: 64
train:
  lr: 5.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 250
  val_every: 250
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 8
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  ray_views: novel
  trainable: [decoder.colour_blending, decoder.slot_to_point, decoder.lifted_to_colour, decoder.colour_mlp]
