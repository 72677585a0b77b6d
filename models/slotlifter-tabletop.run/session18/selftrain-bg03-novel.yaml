# Session 18: as selftrain-bg03.yaml with rays from the novel views only (their labels: train
# scenes 0-149), as the colour recipe trains: with source rays the frozen colour blending can be
# fed features that copy the source view's own pixel, which novel views cannot use (selftrain-bg03
# lost 0.8-0.9 dB val PSNR).
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
train:
  lr: 1.0e-4
  warmup_steps: 100
  lr_half_life: 3000
  max_steps: 1000
  val_every: 250
  val_scenes: 6
  checkpoint_every: 250
  keep_checkpoints: 6
  slot_noise_steps: 1
  lift_anneal_steps: 1
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  pseudo_label_weight: 1.0
  pseudo_label_background_weight: 0.3
  pseudo_labelled_only: true
  ray_views: novel
  trainable: [decoder.blocks, decoder.final_norm, decoder.to_query, decoder.to_key, decoder.log_density_scale]
