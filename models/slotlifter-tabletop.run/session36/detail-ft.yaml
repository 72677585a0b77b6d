# Session 36: stage 8's partition fine-tuned with a detail map (encoder.detail_map: a 64x64 map a
# view from the stem, its last layer starting at zero, so step 0 renders as the shipped file) under
# session 31's losses (RGB-D labels on the rendered slots and slot attention, depth loss 1.0), the
# colour path frozen. Why: two thirds of the wrong foreground pixels sit in the 1 px band on object
# boundaries (sessions 11, 31), and the point features come from a 32x32 map a view for 64x64 targets;
# the labels have sharp boundaries, which the detail map can fit. From models/slotlifter-tabletop.pt.
model:
  encoder:
    detail_map: true
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
train:
  lr: 2.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1500
  val_every: 500
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 8
  slot_noise_steps: 1
  lift_anneal_steps: 1
  depth_loss_weight: 1.0
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
  trainable: [empty_slot, encoder, slot_attention, lifting, embedding, decoder.log_density_scale, decoder.blocks, decoder.final_norm, decoder.to_query, decoder.to_key]
