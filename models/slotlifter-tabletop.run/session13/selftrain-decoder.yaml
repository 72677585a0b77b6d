# Stage 4 (session 13): as selftrain-novel.yaml, but only the decoder trains (encoder and slot attention frozen).
model:
  decoder:
    lifted_colour: true
train:
  lr: 1.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1000
  val_every: 250
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 6
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  pseudo_label_weight: 1.0
  pseudo_labelled_only: true
  trainable: [decoder]
