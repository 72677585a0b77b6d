# Session 29: the colour path for a partition trained from scratch (stages 3, 4 and 5 at once):
# lifted colour, colour blending, the backdrop and the unseen fill on, only the colour path
# training (the partition stays as it is), rays from the novel views only, 32 samples per ray.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
train:
  lr: 5.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 4000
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
