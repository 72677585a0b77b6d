train:
  lr: 2.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 2000
  val_every: 1000
  val_scenes: 6
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_slot_cost: 0.0
  slot_guidance_weight: 3.0
  slot_guidance_render_weight: 1.0
