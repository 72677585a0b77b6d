# Session 30: stage 6's step (session16/colour-p64.yaml) for the partition trained from scratch on
# RGB-D labels (session 29): from the best step of session29/colour.yaml, the same colour path
# (the unseen fill kept on, as it trained) at 64 samples per ray, the number its evaluation uses.
# Only the colour path trains, so the partition stays as session 29 left it.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
  sampling:
    num_points: 64
train:
  lr: 5.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1500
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
