"""Training and evaluation: schedules, optimiser, the training loop, checkpoints, metrics.

`python -m slotlifter_node.training ...` (also under `torchrun`) runs `slotlifter train`.
"""
