# Session 44: the partition's errors sit where touching objects meet (session 30), and of the object rays
# (train.object_ray_fraction, session 37) about one in seventeen lands there (5.8% of the RGB-D labels' object
# pixels border another object). Here a quarter of each scene's rays are drawn from those pixels
# (train.boundary_ray_fraction, new) and a quarter from the objects, the other half uniform as in stage 9's
# recipe (session37/objrays-ft.yaml): a 1500-step fine-tune of the stage 9 partition at session 38's lr 1e-4.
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
  max_steps: 1500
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
  object_ray_fraction: 0.25
  boundary_ray_fraction: 0.25
