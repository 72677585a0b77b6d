# Session 32: stage 8's colour path trained on with the measured-depth tests on (free space carved
# 0.1 units in front of what a source view measured; a view occluded by a surface it measured
# 0.3 units nearer does not blend), at 64 samples, from the shipped file; the partition frozen.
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
  max_steps: 1500
  val_every: 500
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 8
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  ray_views: novel
  trainable: [decoder.colour_blending, decoder.slot_to_point, decoder.lifted_to_colour, decoder.colour_mlp]
