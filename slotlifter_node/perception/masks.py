"""Per-pixel labels from the rendered slot probabilities, at render and at native resolution.

A pixel belongs to object slot k with probability opacity * p_k; the rest (the background
slot's share and the transparent remainder) is "background". Masks at a camera's native
resolution come from bilinearly resampling these probabilities and taking the argmax there:
resampling labels instead (nearest neighbour) would give blocky 8x8 steps at object borders.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.perception.inputs import native_to_pinhole_pixels
from slotlifter_node.perception.rendering import ViewRender


def label_probabilities(render: ViewRender) -> np.ndarray:
    """(h, w, K) float32: channel 0 background-or-nothing, channel k >= 1 object slot k; sums to 1."""
    probs = render.slot_probs * render.opacity[..., None]
    probs[..., 0] += 1.0 - render.opacity
    return probs


def native_label_probabilities(probs: np.ndarray, render_camera: Camera, native: Camera) -> np.ndarray:
    """Resample (h, w, K) probabilities of `render_camera` to the (H, W, K) pixels of `native`.

    The two cameras share a pose; the native one may be larger and distorted.
    """
    pixels = native_to_pinhole_pixels(native, render_camera)
    # grid_sample's align_corners=False puts -1 and 1 on the outer pixel edges, our pixel edges 0 and w
    grid = np.stack([pixels[..., 0] / render_camera.width, pixels[..., 1] / render_camera.height], axis=-1) * 2.0 - 1.0
    channels = torch.from_numpy(np.ascontiguousarray(probs.transpose(2, 0, 1))).unsqueeze(0)
    sampled = F.grid_sample(
        channels, torch.from_numpy(grid).float().unsqueeze(0), mode="bilinear", padding_mode="border", align_corners=False
    )
    return sampled[0].permute(1, 2, 0).numpy()
