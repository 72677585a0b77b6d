"""Scene encoder: a 9-channel (13 with depth input) ResNet-34-trunk U-Net shared by all source views (spec section 1).

Written here (torchvision is not a dependency). Layout as IBRNet's feature network, which the
reference follows: a 7x7 stride-2 stem, three stride-2 basic-block stages (ResNet-34's layer1-3,
no max-pool; layer4 dropped), then two up-sampling steps, each "bilinear x2, 3x3 conv, IN, ELU",
concatenated with the skip of stage 2 (then stage 1) and fused by another 3x3 conv, IN, ELU;
a 1x1 conv gives D_f channels at 1/4 of the input resolution. That fusion conv is what makes the
clevr567 parameter count come out at the reference's 10.39 M.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from slotlifter_node.geometry.rays import camera_grid_rays, depth_points
from slotlifter_node.model.config import EncoderConfig
from slotlifter_node.types import SourceViews

INPUT_CHANNELS = 9  # RGB, world ray direction, camera centre
DEPTH_CHANNELS = 4  # measured surface point (world) and a has-depth flag


def encoder_input(source: SourceViews) -> Tensor:
    """[B, V, 9, H, W]: RGB, per-pixel unit ray direction (world) and the camera centre
    broadcast, so the 2D features carry where they look from."""
    origins, directions = _grid_rays(source)
    geometry = torch.cat([directions, origins], dim=-1).transpose(-1, -2).unflatten(-1, source.image_size)
    return torch.cat([source.images, geometry.to(source.images.dtype)], dim=2)


def depth_input(source: SourceViews) -> Tensor:
    """[B, V, 4, H, W]: each pixel's measured surface point (world, model units) and 1 where it
    has one; zeros where `source.depth` is NaN, and everywhere when it is None."""
    batch, views = source.batch_size, source.num_views
    if source.depth is None:
        return source.images.new_zeros(batch, views, DEPTH_CHANNELS, *source.image_size)
    origins, directions = _grid_rays(source)
    points = depth_points(origins, directions, source.cam_to_world, source.depth.flatten(-2))  # [B, V, H*W, 3]
    measured = torch.isfinite(points).all(dim=-1, keepdim=True)
    channels = torch.cat([torch.where(measured, points, 0.0), measured.to(points.dtype)], dim=-1)
    return channels.transpose(-1, -2).unflatten(-1, source.image_size).to(source.images.dtype)


def _grid_rays(source: SourceViews) -> tuple[Tensor, Tensor]:
    return camera_grid_rays(source.intrinsics, source.cam_to_world, *source.image_size)  # [B, V, H*W, 3] each


def _norm(channels: int) -> nn.InstanceNorm2d:
    return nn.InstanceNorm2d(channels, affine=True)


def _conv3x3(in_channels: int, out_channels: int, stride: int = 1, bias: bool = False) -> nn.Conv2d:
    return nn.Conv2d(in_channels, out_channels, 3, stride=stride, padding=1, bias=bias)


class BasicBlock(nn.Module):
    """ResNet basic block: two 3x3 convs with instance norm and an identity (or 1x1) shortcut."""

    def __init__(self, in_channels: int, out_channels: int, stride: int):
        super().__init__()
        self.conv1, self.norm1 = _conv3x3(in_channels, out_channels, stride), _norm(out_channels)
        self.conv2, self.norm2 = _conv3x3(out_channels, out_channels), _norm(out_channels)
        self.shortcut = nn.Identity()
        if stride != 1 or in_channels != out_channels:
            self.shortcut = nn.Sequential(nn.Conv2d(in_channels, out_channels, 1, stride=stride, bias=False), _norm(out_channels))

    def forward(self, x: Tensor) -> Tensor:
        y = F.relu(self.norm1(self.conv1(x)))
        y = self.norm2(self.conv2(y))
        return F.relu(y + self.shortcut(x))


def _stage(in_channels: int, out_channels: int, num_blocks: int) -> nn.Sequential:
    blocks = [BasicBlock(in_channels, out_channels, stride=2)]
    blocks += [BasicBlock(out_channels, out_channels, stride=1) for _ in range(num_blocks - 1)]
    return nn.Sequential(*blocks)


class _ConvNormELU(nn.Sequential):
    def __init__(self, in_channels: int, out_channels: int):
        super().__init__(_conv3x3(in_channels, out_channels, bias=True), _norm(out_channels), nn.ELU())


class UpStep(nn.Module):
    """Bilinear up-sampling to the skip's size, conv-IN-ELU, concat the skip, conv-IN-ELU."""

    def __init__(self, in_channels: int, skip_channels: int, out_channels: int):
        super().__init__()
        self.up_conv = _ConvNormELU(in_channels, out_channels)
        self.fuse = _ConvNormELU(out_channels + skip_channels, out_channels)

    def forward(self, x: Tensor, skip: Tensor) -> Tensor:
        # to the skip's size rather than x2, so odd image sizes line up
        x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
        return self.fuse(torch.cat([skip, self.up_conv(x)], dim=1))


class DetailStep(nn.Module):
    """Feature map [N, D_f, h, w] + stem output [N, C, 2h, 2w] -> detail map [N, D_f, 2h, 2w].

    Its last conv starts at zero, so the map starts empty and a model trained without it
    (`--init-from`) renders exactly as before until training fills it in."""

    def __init__(self, feature_dim: int, stem_width: int):
        super().__init__()
        self.fuse = _ConvNormELU(feature_dim + stem_width, feature_dim)
        self.out_conv = nn.Conv2d(feature_dim, feature_dim, 1)
        nn.init.zeros_(self.out_conv.weight)
        nn.init.zeros_(self.out_conv.bias)

    def forward(self, features: Tensor, stem: Tensor) -> Tensor:
        context = F.interpolate(features, size=stem.shape[-2:], mode="bilinear", align_corners=False)
        return self.out_conv(self.fuse(torch.cat([stem, context], dim=1)))


class ResUNetEncoder(nn.Module):
    """[N, 9, H, W] (+ [N, 4, H, W] depth input) -> features [N, D_f, ~H/4, ~W/4] and, with
    `detail_map`, a detail map [N, D_f, ~H/2, ~W/2] (else None). N = views of all scenes; each
    view on its own."""

    def __init__(self, config: EncoderConfig):
        super().__init__()
        width1, width2, width3 = config.stage_widths
        blocks1, blocks2, blocks3 = config.stage_blocks
        self.stem = nn.Sequential(
            nn.Conv2d(INPUT_CHANNELS, config.stem_width, 7, stride=2, padding=3, bias=False), _norm(config.stem_width), nn.ReLU()
        )
        self.stage1 = _stage(config.stem_width, width1, blocks1)  # 1/4
        self.stage2 = _stage(width1, width2, blocks2)  # 1/8
        self.stage3 = _stage(width2, width3, blocks3)  # 1/16
        self.up3 = UpStep(width3, width2, width2)  # back to 1/8
        self.up2 = UpStep(width2, width1, width1)  # back to 1/4
        self.out_conv = nn.Conv2d(width1, config.feature_dim, 1)
        self.input_skip = nn.Conv2d(INPUT_CHANNELS, config.feature_dim, 1) if config.input_skip else None
        if self.input_skip is not None:
            # zero at init: the network starts as the paper's and learns how much of the input to let by
            nn.init.zeros_(self.input_skip.weight)
            nn.init.zeros_(self.input_skip.bias)
        # a branch of its own rather than wider stem weights: zero at init, it leaves a model
        # trained without depth unchanged, so `--init-from` can start from one
        self.depth_stem = nn.Conv2d(DEPTH_CHANNELS, config.stem_width, 7, stride=2, padding=3, bias=False) if config.depth_input else None
        if self.depth_stem is not None:
            nn.init.zeros_(self.depth_stem.weight)
        self.detail = DetailStep(config.feature_dim, config.stem_width) if config.detail_map else None

    def forward(self, x: Tensor, depth: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        stem = self._stem(x, depth)
        skip1 = self.stage1(stem)
        skip2 = self.stage2(skip1)
        deepest = self.stage3(skip2)
        features = self.out_conv(self.up2(self.up3(deepest, skip2), skip1))
        if self.input_skip is not None:
            features = features + self.input_skip(F.adaptive_avg_pool2d(x, features.shape[-2:]))
        return features, None if self.detail is None else self.detail(features, stem)

    def _stem(self, x: Tensor, depth: Tensor | None) -> Tensor:
        if self.depth_stem is None:
            return self.stem(x)
        if depth is None:
            raise ValueError("ResUNetEncoder: this encoder takes depth input (encoder.depth_input); pass the depth channels")
        conv, norm, activation = self.stem
        return activation(norm(conv(x) + self.depth_stem(depth)))
