# Session 19, the fifth run: stage 6's colour recipe (session16/colour-p64.yaml, rays drawn
# uniformly from novel views, the colour path alone training) from density-only.yaml's step 500,
# so the colour path adapts to the corrected geometry; the density correction is frozen again.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    density_correction: 32
  sampling:
    num_points: 64
train:
  lr: 5.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1000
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
