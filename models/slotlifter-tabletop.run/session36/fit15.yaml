# Session 36: can the partition fit its labels at all? The control fine-tune (control-ft.yaml) on 15
# train scenes only (30-44: `slotlifter pseudo-labels --rgbd ... --start 30 --stop 45`, pseudo_labelled_only), 600
# steps (each scene about 80 times), scored on those same scenes. From models/slotlifter-tabletop.pt.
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
  max_steps: 600
  val_every: 600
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
  pseudo_labelled_only: true
