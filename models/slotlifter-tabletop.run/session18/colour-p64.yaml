# Session 18: stage 6's colour recipe (session16/colour-p64.yaml, 64 samples per ray, only the
# colour path trains) from the self-trained partition, 1000 steps: the self-training moved the
# point features the colour path reads, and froze the colour path while it did.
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
  max_steps: 1000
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
