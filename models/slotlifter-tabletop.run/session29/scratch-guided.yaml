# Session 29: stage 1 (the preset, from scratch) with the RGB-D labels beside slot guidance:
# the matched cross-entropy on the rendered slots (pseudo_label_weight) and on slot attention's
# weights over the source tokens (pseudo_label_attention_weight), from step 0.
# Labels: slotlifter pseudo-labels --rgbd tabletop-small (all 1000 train scenes, source and novel views).
train:
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
