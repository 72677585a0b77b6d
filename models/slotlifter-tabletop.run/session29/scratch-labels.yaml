# Session 29: stage 1 (the preset, from scratch) with the RGB-D labels instead of slot guidance:
# as scratch-guided.yaml, with slot guidance (its k-means and rendering parts) off.
train:
  slot_guidance_weight: 0.0
  slot_guidance_render_weight: 0.0
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
