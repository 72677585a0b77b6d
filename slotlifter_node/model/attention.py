"""The one multi-head attention of the model, on `F.scaled_dot_product_attention`."""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor, nn


def xavier_linear(in_features: int, out_features: int, bias: bool = True, gain: float = 1.0) -> nn.Linear:
    """Linear layer with xavier-uniform weights and zero bias (the reference's default init)."""
    layer = nn.Linear(in_features, out_features, bias=bias)
    nn.init.xavier_uniform_(layer.weight, gain=gain)
    if bias:
        nn.init.zeros_(layer.bias)
    return layer


def kaiming_linear(in_features: int, out_features: int, nonlinearity: str = "relu", negative_slope: float = 0.0) -> nn.Linear:
    """Linear layer with kaiming-uniform weights for the given activation and zero bias."""
    layer = nn.Linear(in_features, out_features)
    nn.init.kaiming_uniform_(layer.weight, a=negative_slope, nonlinearity=nonlinearity)
    nn.init.zeros_(layer.bias)
    return layer


class MultiHeadAttention(nn.Module):
    """Queries of width `query_dim` attend to keys/values of width `kv_dim`.

    Both are projected to `proj_dim` (split over `num_heads`); the result is projected to
    `out_dim`. `out_gain` scales the output projection's init (deep residual stacks use < 1).
    """

    def __init__(self, query_dim: int, kv_dim: int, proj_dim: int, out_dim: int, num_heads: int, out_gain: float = 1.0):
        super().__init__()
        if proj_dim % num_heads:
            raise ValueError(f"MultiHeadAttention: proj_dim {proj_dim} is not divisible by num_heads {num_heads}")
        self.num_heads = num_heads
        self.to_q = xavier_linear(query_dim, proj_dim)
        self.to_k = xavier_linear(kv_dim, proj_dim)
        self.to_v = xavier_linear(kv_dim, proj_dim)
        self.to_out = xavier_linear(proj_dim, out_dim, gain=out_gain)

    def forward(self, queries: Tensor, keys_values: Tensor) -> Tensor:
        """queries [N, L, query_dim], keys_values [N, M, kv_dim] -> [N, L, out_dim]."""
        q, k, v = (self._split_heads(t) for t in (self.to_q(queries), self.to_k(keys_values), self.to_v(keys_values)))
        attended = F.scaled_dot_product_attention(q, k, v)  # [N, heads, L, proj/heads]
        return self.to_out(attended.transpose(1, 2).flatten(2))

    def _split_heads(self, x: Tensor) -> Tensor:
        return x.unflatten(-1, (self.num_heads, -1)).transpose(1, 2)
