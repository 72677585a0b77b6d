# Session 38: session 37's objrays-ft with the table's (background) label rays at full weight (1.0 instead of 0.3),
# as a 1000-step fine-tune of objrays-ft's step 3000 (the partition shipped as stage 9): with half the rays on the
# objects the table has half the rays it had, and the object slots took some of it (val ARI 0.844 -> 0.796). Does full
# weight win the table back without giving up the objects' partition? lr 1e-4, where the run's own stood at step 3000;
# objrays-ft resumed to step 4000 is the control.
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
  pseudo_label_background_weight: 1.0
  trainable: [empty_slot, encoder, slot_attention, lifting, embedding, decoder.log_density_scale, decoder.blocks, decoder.final_norm, decoder.to_query, decoder.to_key]
  object_ray_fraction: 0.5
