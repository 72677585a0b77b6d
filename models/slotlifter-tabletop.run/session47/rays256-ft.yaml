# Session 47: stage 10's partition recipe (session44/edges10-ft.yaml: a tenth of each scene's rays on the labelled
# borders of touching objects, 0.4 on the objects, the rest uniform; lr 1e-4, 1500 steps from stage 9's file) with
# twice the rays a scene a step (256 instead of 128): the model under-fits its labels (session 28), and a step of
# 2 x 128 rays is a noisy gradient.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
train:
  ray_batch: 256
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
  object_ray_fraction: 0.4
  boundary_ray_fraction: 0.1
