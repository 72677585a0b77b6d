# Session 51: the whole retraining chain (tools/retrain_tabletop.sh --also this file) with the density a softplus of
# the slot logits instead of the paper's ReLU (Eq. 4). Seed 0's first stage died with the ReLU (session 48) and lived
# with softplus (session 50); this asks whether the chain's file is as good, paired with the ReLU chain of sessions 48-50.
model:
  decoder:
    density_activation: softplus
