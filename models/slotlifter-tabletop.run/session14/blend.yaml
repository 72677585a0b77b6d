# Stage 4 (session 14), from the shipped weights: colour blending (decoder.colour_blending)
# with only the colour path and the new blending training, so every segmentation score
# stays where it was. Rays from every view, source and novel (the default).
model:
  decoder:
    lifted_colour: true
    colour_blending: true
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
  trainable: [decoder.colour_blending, decoder.slot_to_point, decoder.lifted_to_colour, decoder.colour_mlp]
