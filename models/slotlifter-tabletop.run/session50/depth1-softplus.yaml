# Session 50: session29/depth1.yaml (stage 8's second run: the depth loss raised) for a partition trained with the density a
# softplus of the slot logits (scratch-guided-softplus.yaml): its weights mean a softplus density, so this run needs it too.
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
model:
  decoder:
    density_activation: softplus
