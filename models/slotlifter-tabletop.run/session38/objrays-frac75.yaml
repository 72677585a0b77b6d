# Session 38: session 37's objrays-ft with three quarters of each scene's rays on the objects (0.75 instead of 0.5),
# as a 1000-step fine-tune of objrays-ft's step 3000 (the partition shipped as stage 9) at lr 1e-4: from step 3000
# the run at 0.5 rose no further (its step 4000 is the control): does a larger object share move FG-ARI again?
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
train:
  lr: 1.0e-4
  warmup_steps: 100
  lr_half_life: 1000
  max_steps: 1000
  val_every: 500
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 12
  slot_noise_steps: 1
  lift_anneal_steps: 1
  depth_loss_weight: 1.0
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
  trainable: [empty_slot, encoder, slot_attention, lifting, embedding, decoder.log_density_scale, decoder.blocks, decoder.final_norm, decoder.to_query, decoder.to_key]
  object_ray_fraction: 0.75
