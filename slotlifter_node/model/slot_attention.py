"""Slot attention over the tokens of all source views, with learnable queries (spec section 1).

BO-QSA: the first iterations run without gradient; the last one starts from their (detached)
result plus a straight-through term, so the learnable queries receive the last iteration's
gradient as if they had been its input.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from slotlifter_node.model.attention import kaiming_linear, xavier_linear
from slotlifter_node.model.config import SlotAttentionConfig


def drop_path(x: Tensor, probability: float, training: bool) -> Tensor:
    """Stochastic depth: zero a residual branch per leading-dim sample, rescale the kept ones."""
    if not training or probability == 0.0:
        return x
    keep = torch.rand((x.shape[0],) + (1,) * (x.dim() - 1), device=x.device, dtype=x.dtype) >= probability
    return x * keep / (1.0 - probability)


class SlotAttention(nn.Module):
    """tokens [B, N, D_f] (+ mask) -> slots [B, K, S] and last-iteration attention [B, K, N]."""

    def __init__(self, config: SlotAttentionConfig, input_dim: int):
        super().__init__()
        slot_dim = config.slot_dim
        self.config = config
        self.queries = nn.Parameter(torch.empty(1, config.num_slots, slot_dim))
        nn.init.xavier_uniform_(self.queries)
        self.norm_tokens = nn.LayerNorm(input_dim)
        self.norm_slots = nn.LayerNorm(slot_dim)
        self.to_q = xavier_linear(slot_dim, slot_dim, bias=False)
        self.to_k = xavier_linear(input_dim, slot_dim, bias=False)
        self.to_v = xavier_linear(input_dim, slot_dim, bias=False)
        self.gru = nn.GRUCell(slot_dim, slot_dim)
        nn.init.xavier_uniform_(self.gru.weight_ih)
        nn.init.orthogonal_(self.gru.weight_hh)
        nn.init.zeros_(self.gru.bias_ih)
        nn.init.zeros_(self.gru.bias_hh)
        self.norm_mlp = nn.LayerNorm(slot_dim)
        self.mlp = nn.Sequential(
            kaiming_linear(slot_dim, config.mlp_ratio * slot_dim), nn.ReLU(), xavier_linear(config.mlp_ratio * slot_dim, slot_dim)
        )

    def initial_slots(self, batch_size: int, noise: float) -> Tensor:
        """[B, K, S]: mu + noise * |mu| * N(0, 1), the noise cosine-annealed by the caller."""
        mu = self.queries.expand(batch_size, -1, -1)
        if noise == 0.0:
            return mu
        return mu + noise * mu.detach().abs() * torch.randn_like(mu)

    def forward(self, tokens: Tensor, token_mask: Tensor, initial: Tensor) -> tuple[Tensor, Tensor]:
        """tokens [B, N, D_f]; token_mask [B, N] bool (False = padded view, no influence);
        initial [B, K, S]. Returns slots [B, K, S] and attention [B, K, N]."""
        tokens = self.norm_tokens(tokens)
        keys, values = self.to_k(tokens), self.to_v(tokens)
        slots = initial.detach()
        with torch.no_grad():
            for _ in range(self.config.iterations - 1):
                slots, _ = self._iterate(slots, keys, values, token_mask)
        slots = slots.detach() + initial - initial.detach()
        return self._iterate(slots, keys, values, token_mask)

    def _iterate(self, slots: Tensor, keys: Tensor, values: Tensor, token_mask: Tensor) -> tuple[Tensor, Tensor]:
        batch, num_slots, slot_dim = slots.shape
        queries = self.to_q(self.norm_slots(slots))
        # Softmax over the SLOTS axis (slots compete for each token) is attention with the tokens
        # as queries and the slots as keys; an identity value returns the weights themselves.
        identity = torch.eye(num_slots, device=slots.device, dtype=slots.dtype).expand(batch, -1, -1)
        attention = F.scaled_dot_product_attention(keys, queries, identity).transpose(1, 2)  # [B, K, N]
        attention = attention * token_mask[:, None, :].to(attention.dtype)
        weights = attention / (attention.sum(dim=-1, keepdim=True) + self.config.normalisation_offset)
        updates = weights @ values  # [B, K, S]
        slots = self.gru(updates.reshape(-1, slot_dim), slots.reshape(-1, slot_dim)).reshape(batch, num_slots, slot_dim)
        slots = slots + drop_path(self.mlp(self.norm_mlp(slots)), self.config.drop_path, self.training)
        return slots, attention
