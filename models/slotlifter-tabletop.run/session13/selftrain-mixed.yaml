# Stage 4 (session 13): self-training on pseudo-labels (`slotlifter pseudo-labels` of the shipped weights, train scenes 0-299), from the shipped weights; every train scene, labelled or not.
model:
  decoder:
    lifted_colour: true
train:
  lr: 1.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1500
  val_every: 250
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 6
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 1.0
  slot_guidance_render_weight: 0.0
  pseudo_label_weight: 1.0
  trainable: []
