# Session 37: session 36's control fine-tune (control-ft.yaml) with four times the rays per scene and step
# (512): more of each visited scene's labelled pixels per visit, at 2.2 times the step time.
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
  ray_batch: 512
