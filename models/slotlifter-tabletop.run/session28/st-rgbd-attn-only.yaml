# Session 28: st-rgbd-attn with one label-to-slot matching: the RGB-D labels train slot attention's
# weights only (pseudo_label_attention_weight 1, pseudo_label_weight 0), and the renders follow slot
# attention's partition (slot_guidance_render_weight 0.3, as in stage 2). Every weight trains.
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
  slot_guidance_render_weight: 0.3
  pseudo_label_weight: 0.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
  pseudo_labelled_only: true
