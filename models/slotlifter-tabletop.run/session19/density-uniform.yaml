# Session 19, the third run: density-d01.yaml with rays drawn uniformly (no object rays), i.e.
# stage 6's recipe (session16/colour-p64.yaml) with the density correction training too.
# The density correction (decoder.density_correction, new, zero at init) trained from
# the shipped stage 6 file, together with stage 6's colour path; the
# partition's weights stay frozen. Rays from novel views.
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
  max_steps: 2000
  val_every: 500
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 8
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  depth_loss_weight: 0.1
  ray_views: novel
  trainable: [decoder.density_correction, decoder.colour_blending, decoder.slot_to_point, decoder.lifted_to_colour, decoder.colour_mlp]
