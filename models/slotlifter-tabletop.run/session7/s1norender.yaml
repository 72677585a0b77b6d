train:
  slot_guidance_render_weight: 0.0
  max_steps: 6000
  checkpoint_every: 500
