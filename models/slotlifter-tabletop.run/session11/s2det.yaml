model:
  encoder:
    detail_map: true
train:
  lr: 2.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1500
  val_every: 500
  val_scenes: 6
  checkpoint_every: 500
  keep_checkpoints: 4
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_slot_cost: 0.0
  slot_guidance_render_weight: 0.0
