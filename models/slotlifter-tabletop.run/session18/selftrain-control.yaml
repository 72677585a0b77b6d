# Session 18: the control of the selftrain-bg03 runs - the same fine-tune (partition path, AdamW
# 1e-4) with no pseudo-label loss, so on all 1000 train scenes (a weight of 0 takes no label
# folder), 250 steps: how much PSNR does the fine-tune itself cost?
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
train:
  lr: 1.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 250
  val_every: 250
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 6
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  pseudo_label_weight: 0.0
  trainable: [decoder.blocks, decoder.final_norm, decoder.to_query, decoder.to_key, decoder.log_density_scale]
