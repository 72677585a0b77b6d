# Session 31: stage 8's partition trained further, its colour path frozen. From the shipped weights
# before fp16 (session 30's colour-p64 step 1000), depth1.yaml's losses (RGB-D labels on the rendered
# slots and on slot attention's weights, depth loss 1.0, slot guidance as the preset) for 2000 more
# steps: every parameter but the colour path (decoder.colour_blending, slot_to_point,
# lifted_to_colour, colour_mlp) trains, so the colour those read stays as shipped.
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
  max_steps: 2000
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
