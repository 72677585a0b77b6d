# Session 53: the matched cross-entropy of the rendered slots against the RGB-D labels at three times its weight
# (train.pseudo_label_weight 3; every RGB-D-label run so far used 1). Laid over a recipe (`--config` twice). The
# partition underfits its labels (session 36: 0.85 FG-ARI on its own training scenes where the labels score 0.95);
# session 45 tripled the loss on slot attention's weights and gained nothing on val, this one weighs the masks the
# metrics read.
train:
  pseudo_label_weight: 3.0
