# Session 38: objrays-frac75.yaml (three quarters of the rays on the objects) with the table's label rays at full
# weight (objrays-bg1.yaml's 1.0): the two fine-tunes of stage 9's partition together, 1000 steps from objrays-ft's
# step 3000, lr 1e-4. Each alone moved FG-ARI and ARI against each other on val; together?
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
  object_ray_fraction: 0.75
