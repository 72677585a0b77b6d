# Session 48: session29/scratch-guided.yaml (stage 8's first run, from random weights) with train.seed 2 instead of 0.
# Seed 0 rendered nothing from step 175 on this machine (zero density on every ray, a dead ReLU; session 29's seed-0
# run on the machine of then lived): the draw, not the recipe, decides whether the density survives its first steps.
train:
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
  seed: 2
