# Control for stage 5 (session 15): stage 4 trained 3000 steps more with the same settings and no
# scene colours, to tell the summaries from the extra steps.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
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
