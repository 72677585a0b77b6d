# Session 37: session 36's control fine-tune (control-ft.yaml) with half of each scene's training rays drawn
# on the objects (train.object_ray_fraction 0.5: pixels whose measured depth lies in the locality box, label
# free). Drawn uniformly, about one ray in ten lands on an object: 12 object rays a scene a step for the labels
# to teach the partition where FG-ARI scores. 3000 steps (session 10 tried it before the labels existed).
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
train:
  lr: 2.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 3000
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
  object_ray_fraction: 0.5
