# Session 41: session29/depth1.yaml (the depth loss 10 times stronger at stage 2's learning rate, 1000 steps) for
# the partition that drew half its rays on the objects from step 0 (session38/scratch-objrays.yaml, run in
# session 40), with the same object share kept, so the fine-tune does not trade back the FG-ARI it gained.
train:
  lr: 2.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1000
  val_every: 500
  val_scenes: 3
  checkpoint_every: 250
  keep_checkpoints: 4
  slot_noise_steps: 1
  lift_anneal_steps: 1
  depth_loss_weight: 1.0
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
  object_ray_fraction: 0.5
