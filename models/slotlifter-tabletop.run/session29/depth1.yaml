# Session 29: from scratch-guided's step 5000 (val-10 object depth error 0.358, against 0.089 at
# step 2000: the object slots put density in front of the objects), the same losses with the
# depth loss 10 times stronger, at stage 2's learning rate.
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
