"""Point-slot joint decoding: allocation transformer, point-slot mapping, density and colour (spec section 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from slotlifter_node.model.attention import MultiHeadAttention, kaiming_linear, xavier_linear
from slotlifter_node.model.config import DecoderConfig
from slotlifter_node.model.lifting import ViewSamples
from slotlifter_node.model.slot_attention import drop_path

# index of the background slot in SceneEncoding.slots (0 is the learned empty slot)
BACKGROUND_SLOT = 1
_LEAKY_SLOPE = 0.01


@dataclass(frozen=True)
class PointDecoding:
    """Per-point decoder output. N = R*P points, rays contiguous (P consecutive points a ray).

    density: [B, N] >= 0.   colour: [B, N, 3] in [0, 1], or None when not asked for.
    slot_weights: [B, N, K+1] point-slot mapping probabilities, index 0 the empty slot.
    """

    density: Tensor
    colour: Tensor | None
    slot_weights: Tensor


class AllocationBlock(nn.Module):
    """Cross-attention to the slots, 1D conv along the ray, FFN, self-attention along the ray."""

    def __init__(self, config: DecoderConfig, point_dim: int, slot_dim: int, drop_path_rate: float, out_gain: float):
        super().__init__()
        self.drop_path_rate = drop_path_rate
        self.cross_norm = nn.LayerNorm(point_dim)
        self.cross_attention = MultiHeadAttention(point_dim, slot_dim, point_dim, point_dim, config.num_heads, out_gain)
        self.ray_conv = nn.Conv1d(point_dim, point_dim, kernel_size=3, padding=1)
        self.ffn = nn.Sequential(
            nn.LayerNorm(point_dim),
            kaiming_linear(point_dim, config.ffn_ratio * point_dim),
            nn.ReLU(),
            xavier_linear(config.ffn_ratio * point_dim, point_dim, gain=out_gain),
        )
        self.self_norm = nn.LayerNorm(point_dim)
        self_width = point_dim // config.self_attention_width_ratio
        self.self_attention = MultiHeadAttention(point_dim, point_dim, self_width, point_dim, config.num_heads, out_gain)

    def forward(self, x: Tensor, slots: Tensor, points_per_ray: int) -> Tensor:
        """x [B, N, D], slots [B, K+1, S] -> [B, N, D]."""
        batch, num_points, width = x.shape
        attended = self.cross_attention(self.cross_norm(x), slots)
        # kernel-3 conv over neighbouring points of the same ray: adjacent points tend to share a slot
        along_ray = attended.reshape(-1, points_per_ray, width).transpose(1, 2)
        conv = F.relu(self.ray_conv(along_ray)).transpose(1, 2).reshape(batch, num_points, width)
        # the FFN reads the conv output (not the updated stream), as in the reference
        x = x + self._drop(conv, points_per_ray) + self._drop(self.ffn(conv), points_per_ray)
        rays = self.self_norm(x).reshape(-1, points_per_ray, width)
        return x + self.self_attention(rays, rays).reshape(batch, num_points, width)

    def _drop(self, branch: Tensor, points_per_ray: int) -> Tensor:
        # one drop decision per ray, so a ray's points stay consistent with each other
        per_ray = branch.reshape(-1, points_per_ray, branch.shape[-1])
        return drop_path(per_ray, self.drop_path_rate, self.training).reshape(branch.shape)


class ColourBlending(nn.Module):
    """Colour as a blend of the colours the source views show at a point, mixed per point with the
    decoder's own colour (image-based rendering, as in IBRNet; not in the paper).

    The decoder's colour MLP must squeeze texture through a few linear layers of a view-averaged
    feature; reading the source pixels directly keeps it sharp. Each view's weight comes from the
    point's decoded feature, what the view shows there, how far that is from the views' mean (an
    occluded view shows something else) and how close the view's ray is to the target ray.
    """

    def __init__(self, point_dim: int, view_dim: int, hidden: int):
        super().__init__()
        self.view_score = nn.Sequential(kaiming_linear(point_dim + 2 * view_dim + 1, hidden), nn.ReLU(), xavier_linear(hidden, 1))
        self.mix = xavier_linear(point_dim, 1)

    def forward(self, x: Tensor, views: ViewSamples, colour: Tensor) -> Tensor:
        """x [B, N, D] decoded point features; colour [B, N, 3] the decoder's own -> [B, N, 3].
        Points no view sees keep the decoder's colour."""
        visible = views.visible  # [B, V, N]
        weights = visible.to(x.dtype)[..., None]
        mean = (weights * views.values).sum(dim=1) / weights.sum(dim=1).clamp(min=1.0)  # [B, N, C]
        per_view = torch.cat(
            [x[:, None].expand(-1, visible.shape[1], -1, -1), views.values, views.values - mean[:, None], views.cosine[..., None]], dim=-1
        )
        logits = self.view_score(per_view)[..., 0].masked_fill(~visible, float("-inf"))  # [B, V, N]
        blend_weights = torch.nan_to_num(torch.softmax(logits, dim=1))  # all-invisible points: 0
        blended = (blend_weights[..., None] * views.values[..., :3]).sum(dim=1)
        share = torch.sigmoid(self.mix(x)) * visible.any(dim=1)[..., None].to(x.dtype)  # [B, N, 1]
        return share * blended + (1 - share) * colour


class DensityCorrection(nn.Module):
    """A log-scale factor [B, N] on each point's slot density from its decoded feature [B, N, D]."""

    def __init__(self, point_dim: int, hidden: int):
        super().__init__()
        self.mlp = nn.Sequential(kaiming_linear(point_dim, hidden), nn.ReLU(), nn.Linear(hidden, 1))
        # zero at init: a trained model renders the same until the correction trains
        nn.init.zeros_(self.mlp[-1].weight)
        nn.init.zeros_(self.mlp[-1].bias)

    def forward(self, x: Tensor) -> Tensor:
        return self.mlp(x)[..., 0]


class PointDecoder(nn.Module):
    """Point features + slots -> density, colour and point-slot weights."""

    def __init__(self, config: DecoderConfig, point_dim: int, slot_dim: int, feature_dim: int):
        super().__init__()
        rates = [config.drop_path * block / max(config.num_blocks - 1, 1) for block in range(config.num_blocks)]
        out_gain = (3 * config.num_blocks) ** -0.5  # keeps the residual stream's scale over the blocks
        self.blocks = nn.ModuleList(AllocationBlock(config, point_dim, slot_dim, rate, out_gain) for rate in rates)
        self.final_norm = nn.LayerNorm(point_dim)
        self.to_query = xavier_linear(point_dim, point_dim)
        self.to_key = xavier_linear(slot_dim, point_dim)
        self.slot_to_point = xavier_linear(slot_dim, point_dim)
        self.log_density_scale = nn.Parameter(torch.zeros(()))  # s_sigma of Eq. 4, exp(0) = 1 at init
        self.density_activation = F.softplus if config.density_activation == "softplus" else F.relu
        layers: list[nn.Module] = []
        width = point_dim
        for _ in range(config.colour_layers):
            layers += [kaiming_linear(width, config.colour_hidden, "leaky_relu", _LEAKY_SLOPE), nn.LeakyReLU(_LEAKY_SLOPE)]
            width = config.colour_hidden
        self.colour_mlp = nn.Sequential(*layers, xavier_linear(width, 3))
        self.lifted_to_colour = nn.Linear(point_dim, point_dim) if config.lifted_colour else None
        if self.lifted_to_colour is not None:
            # zero at init: colour starts from the slots alone, as in the paper
            nn.init.zeros_(self.lifted_to_colour.weight)
            nn.init.zeros_(self.lifted_to_colour.bias)
        self.colour_blending = ColourBlending(point_dim, 3 + feature_dim, config.colour_blend_hidden) if config.colour_blending else None
        self.density_correction = DensityCorrection(point_dim, config.density_correction) if config.density_correction else None

    def forward(
        self,
        lifted: Tensor,
        embedding: Tensor,
        slots: Tensor,
        points_per_ray: int,
        outside_box: Tensor | None,
        views: ViewSamples | None = None,
        *,
        with_colour: bool = True,
    ) -> PointDecoding:
        """lifted, embedding [B, N, D] (lifted feature, E_p); slots [B, K+1, S] with the empty slot
        first; outside_box [B, N] bool: points only the empty and background slots may take (None = off);
        views: what the source views show at the points, which colour blending needs (else unused);
        with_colour: False skips the colour path (PointDecoding.colour None)."""
        x = lifted + embedding
        for block in self.blocks:
            x = block(x, slots, points_per_ray)
        x = self.final_norm(x)
        # The mapping needs its raw logits (density, Eq. 4) and weights (instance maps), which
        # scaled_dot_product_attention does not return, so it is written out here.
        logits = self.to_query(x) @ self.to_key(slots).transpose(1, 2) / math.sqrt(x.shape[-1])  # [B, N, K+1]
        masked = logits if outside_box is None else _locality(logits, outside_box)
        slot_weights = torch.softmax(masked, dim=-1)
        density = self.log_density_scale.exp() * (slot_weights[..., 1:] * self.density_activation(logits[..., 1:])).sum(dim=-1)
        if self.density_correction is not None:
            density = density * self.density_correction(x).exp()
        colour = self._colour(x, lifted, embedding, slot_weights @ slots, views) if with_colour else None
        return PointDecoding(density=density, colour=colour, slot_weights=slot_weights)

    def _colour(self, x: Tensor, lifted: Tensor, embedding: Tensor, point_slots: Tensor, views: ViewSamples | None) -> Tensor:
        """x, lifted, embedding [B, N, D]; point_slots [B, N, S] (the slot mixture) -> colour [B, N, 3]."""
        features = self.slot_to_point(point_slots) + embedding
        if self.lifted_to_colour is not None:
            features = features + self.lifted_to_colour(lifted)
        colour = torch.tanh(self.colour_mlp(features)) / 2 + 0.5
        if self.colour_blending is not None:
            if views is None or views.cosine is None:
                raise ValueError("PointDecoder: colour_blending needs the source views' samples with their cosines (views)")
            colour = self.colour_blending(x, views, colour)
        return colour


def _locality(logits: Tensor, outside_box: Tensor) -> Tensor:
    """-inf for every object slot (index >= 2) of points outside the background box."""
    object_slots = torch.arange(logits.shape[-1], device=logits.device) > BACKGROUND_SLOT
    return logits.masked_fill(outside_box[..., None] & object_slots, float("-inf"))
