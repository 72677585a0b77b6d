# Session 29: as scratch-guided.yaml, without the rendering part of slot guidance: the RGB-D labels
# now tell the rendered slots where objects are, and stage 2 (session 6) found that part pulls the
# renders towards slot attention's own, worse partition once the slots have separated.
train:
  slot_guidance_render_weight: 0.0
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
