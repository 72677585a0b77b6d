"""Novel views rendered by several checkpoints, side by side: image, render, squared error, depth.

    python tools/compare_renders.py A.pt B.pt --data data/tabletop-64 --split val --views 1:1 9:3 --out fig.png

Each `--views` item is SCENE:VIEW (the split's scene index, the scene's novel-view index). A row per view and
checkpoint, the checkpoints' rows of one view together: the camera image, the render, its squared error
(x`--error-gain`, clipped), the rendered depth (near black, far white). The PSNR of each row is printed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
import torch

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import render_view
from slotlifter_node.training.metrics import psnr


def figure_row(image: np.ndarray, render: np.ndarray, depth: np.ndarray, near: float, far: float, error_gain: float) -> np.ndarray:
    """image, render (H, W, 3) in [0, 1], depth (H, W) model units -> (H, 4W, 3) in [0, 1]."""
    error = np.clip(((render - image) ** 2).mean(axis=-1) * error_gain, 0.0, 1.0)
    shade = np.clip((depth - near) / (far - near), 0.0, 1.0)
    return np.concatenate([image, np.clip(render, 0.0, 1.0), np.repeat(error[..., None], 3, -1), np.repeat(shade[..., None], 3, -1)], axis=1)


def parse_view(text: str) -> tuple[int, int]:
    """'SCENE:VIEW' -> (scene index, novel-view index)."""
    try:
        scene, view = (int(part) for part in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--views: expected SCENE:VIEW (two integers), got {text!r}") from None
    return scene, view


@torch.no_grad()
def render_rows(checkpoint: Path, data: Path, split: str, views: list[tuple[int, int]], points_per_ray: int, error_gain: float) -> list[np.ndarray]:
    """One figure row per (scene, novel view), rendered by `checkpoint`."""
    model, preset, _ = load_checkpoint(checkpoint)
    model = model.eval().with_points_per_ray(points_per_ray)
    dataset = SceneRayDataset(open_scenes(data, split, num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)
    rows = []
    for scene_index, view_index in views:
        scene = dataset.full_scene(scene_index)
        novel = [view for view in scene.views if view.role != "source"]
        if not 0 <= view_index < len(novel):
            raise SystemExit(f"--views {scene_index}:{view_index}: scene {scene.scene_id} has {len(novel)} novel views")
        view = novel[view_index]
        rendered = render_view(model, model.encode_scene(scene.source.batched()), view, dataset.near, dataset.far, 4096)
        image = view.target.rgb.reshape(view.height, view.width, 3).numpy()
        print(f"{checkpoint} scene {scene.scene_id} novel view {view_index}: PSNR {psnr(torch.from_numpy(rendered.rgb), torch.from_numpy(image)):.2f} dB")
        rows.append(figure_row(image, rendered.rgb, rendered.depth, dataset.near, dataset.far, error_gain))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", type=Path, nargs="+")
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--split", default="val")
    parser.add_argument("--views", type=parse_view, nargs="+", required=True, help="SCENE:VIEW items")
    parser.add_argument("--points-per-ray", type=int, default=64)
    parser.add_argument("--error-gain", type=float, default=20.0)
    parser.add_argument("--scale", type=int, default=3, help="pixel repeat of the saved figure")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    configure_cpu_runtime()
    per_checkpoint = [render_rows(path, args.data, args.split, args.views, args.points_per_ray, args.error_gain) for path in args.checkpoints]
    figure = np.concatenate([rows[i] for i in range(len(args.views)) for rows in per_checkpoint], axis=0)
    figure = np.repeat(np.repeat(figure, args.scale, axis=0), args.scale, axis=1)
    cv2.imwrite(str(args.out), cv2.cvtColor((figure * 255).round().astype(np.uint8), cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
