"""The files of a pseudo-label folder (made by `training.pseudo_labels`, read by the datasets).

DIR/<scene_id>.npz: for each labelled camera of the scene, an (H, W) uint8 array of segment ids
at the data set's target size, the same id for the same segment in every camera of the scene
(0 = background: a model's background slot, or the table for RGB-D labels; the loss matches the
other ids to slots). DIR/pseudo_labels.yaml: what made them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

INFO_FILE = "pseudo_labels.yaml"
NO_LABEL = -1
"""The label of a ray whose scene or camera has no pseudo-label."""


def label_path(directory: Path, scene_id: str) -> Path:
    return Path(directory) / f"{scene_id}.npz"


def read_scene_labels(directory: Path, scene_id: str) -> dict[str, np.ndarray]:
    """{camera name: (H, W) uint8 slot index} of one scene; {} when the scene has no file."""
    path = label_path(directory, scene_id)
    if not path.is_file():
        return {}
    with np.load(path) as stored:
        return {name: stored[name] for name in stored.files}


def write_scene_labels(directory: Path, scene_id: str, labels: dict[str, np.ndarray]) -> None:
    """Write then rename, so a job stopped mid-write leaves no half file that resuming would skip."""
    path = label_path(directory, scene_id)
    partial = path.with_suffix(".part.npz")
    np.savez_compressed(partial, **labels)
    partial.replace(path)


def check_or_write_info(directory: Path, info: dict) -> None:
    """Labels in one folder must come from one checkpoint and one setting: write `info` to a new
    folder, or fail if the folder's own differs."""
    path = Path(directory) / INFO_FILE
    if path.is_file():
        existing = yaml.safe_load(path.read_text())
        if existing != info:
            raise ValueError(f"{directory}: holds pseudo-labels made with {existing}, not {info}; choose another folder")
        return
    path.write_text(yaml.safe_dump(info, sort_keys=False))
