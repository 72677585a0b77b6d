# Session 18: as selftrain-bg03.yaml with the pseudo-label loss at weight 0.3 instead of 1, 500 steps:
# does a weaker pull on the partition cost less PSNR (1.0 cost 1.0-1.2 dB val-6 PSNR by step 250)?
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
train:
  lr: 1.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 500
  val_every: 250
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 6
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  pseudo_label_weight: 0.3
  pseudo_label_background_weight: 0.3
  pseudo_labelled_only: true
  trainable: [decoder.blocks, decoder.final_norm, decoder.to_query, decoder.to_key, decoder.log_density_scale]
