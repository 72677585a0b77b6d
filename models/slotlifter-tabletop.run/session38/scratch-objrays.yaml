# Session 38: stage 8's first run (session29/scratch-guided.yaml: the preset from random weights, RGB-D labels beside
# slot guidance) with half of each scene's rays on the objects from step 0 (train.object_ray_fraction 0.5). As a
# fine-tune the object share and the table's weight traded FG-ARI against ARI; does a partition that sees the object
# rays from the start learn both?
train:
  pseudo_label_weight: 1.0
  pseudo_label_attention_weight: 1.0
  pseudo_label_background_weight: 0.3
  object_ray_fraction: 0.5
