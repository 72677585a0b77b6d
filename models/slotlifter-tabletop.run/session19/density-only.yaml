# Session 19, the fourth run: density.yaml with the density correction alone training (the colour
# path frozen, so the object rays cannot bias it); the partition's weights stay frozen too.
# Rays from novel views, 30 % of them on the objects, where the rendered depth is worst (val 0-9: median error 0.03 model units on objects, 0.01 on the table).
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
  val_every: 500
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 8
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  depth_loss_weight: 1.0
  object_ray_fraction: 0.3
  ray_views: novel
  trainable: [decoder.density_correction]
