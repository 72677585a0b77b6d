# Session 18: as selftrain-bg03-novel.yaml (novel-view rays, background rays at weight 0.3) with
# the whole decoder training, colour path included, at 64 samples per ray (the colour recipe's
# spacing): the partition-only runs lost about 0.9 dB val PSNR that 1000 steps of the colour recipe
# afterwards did not win back.
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
  sampling:
    num_points: 64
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
  trainable: [decoder]
