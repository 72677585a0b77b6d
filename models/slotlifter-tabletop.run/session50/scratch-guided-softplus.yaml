# Session 50: session29/scratch-guided.yaml (stage 8's first run, from random weights, seed 0) with the density a softplus
# of the slot logits instead of a ReLU. With the ReLU this seed rendered nothing from step 175 on this machine (session 48):
# does a density that cannot reach zero live, and does it partition as well?
train:
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
  seed: 0
model:
  decoder:
    density_activation: softplus
