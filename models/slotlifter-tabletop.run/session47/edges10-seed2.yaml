# Session 47: session44/edges10-ft.yaml (stage 10's partition recipe) unchanged but for the seed of the data order and
# the rays each step draws (train.seed 2; stage 10's run had 0, session 47's second draw 1), from the same start (stage 9's file): how far three
# draws of one recipe lie apart on val 40-69, against which every single-run comparison since session 37 stands.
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
  object_ray_fraction: 0.4
  boundary_ray_fraction: 0.1
  seed: 2
