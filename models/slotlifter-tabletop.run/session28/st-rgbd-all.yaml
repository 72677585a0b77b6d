# Session 28: stage 7's recipe with every weight training (session 22's selftrain-bg03-fill.yaml) on RGB-D region-growing labels
# (slotlifter pseudo-labels --rgbd tabletop-small, all 1000 train scenes, source and novel views)
# instead of stage 6's refined segmentation. Encoder and slot attention train too (the colour loss stays on).
model:
  decoder:
    lifted_colour: true
    colour_blending: true
    backdrop_grid: 8
    unseen_fill: true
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
