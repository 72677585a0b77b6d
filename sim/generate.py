"""Data set generation: scenes -> rendered source and novel views -> the shared on-disk format.

Scene i of a data set with seed X is fully determined by (X, i): its objects come from
`make_scene(scene_seed)`, its cameras from a generator seeded by scene_seed, so a data set can
be resumed (finished scenes are kept, an unfinished one is redone), parallelised in any order,
and re-rendered later through another rig (`rerender`).
"""

from __future__ import annotations

import multiprocessing
from pathlib import Path

import numpy as np
from tqdm import tqdm

from slotlifter_node.data.format import (
    INDEX_FILE,
    DatasetIndex,
    SceneMeta,
    SceneRecord,
    ViewImages,
    is_scene_complete,
    read_dataset_index,
    scene_dir,
    write_dataset_index,
    write_scene,
)
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig, load_rig
from slotlifter_sim.config import GenerateConfig, RenderSettings, SceneConfig
from slotlifter_sim.renderer import render_views
from slotlifter_sim.rig_jitter import jitter_rig, novel_cameras
from slotlifter_sim.scenes import make_scene


def split_scene_ids(config: GenerateConfig) -> dict[str, tuple[str, ...]]:
    """train, val, test: consecutive scene ids, train first."""
    default = round(config.scenes / 12) or (1 if config.scenes >= 3 else 0)
    val = default if config.val_scenes is None else config.val_scenes
    test = default if config.test_scenes is None else config.test_scenes
    train = config.scenes - val - test
    if train < 0 or val < 0 or test < 0:
        raise ValueError(f"{config.scenes} scenes cannot hold {val} validation and {test} test scenes")
    ids = [scene_id(i) for i in range(config.scenes)]
    return {"train": tuple(ids[:train]), "val": tuple(ids[train : train + val]), "test": tuple(ids[train + val :])}


def scene_id(index: int) -> str:
    return f"{index:06d}"


def scene_seed(dataset_seed: int, index: int) -> int:
    return int(np.random.SeedSequence([dataset_seed, index]).generate_state(1)[0])


def scene_cameras(config: GenerateConfig, rig: Rig, seed: int) -> tuple[tuple[Camera, ...], tuple[str, ...]]:
    """The source cameras (jittered or the rig's first n) and novel cameras of one scene."""
    rng = np.random.default_rng([seed, 1])
    count = int(rng.integers(config.views_per_scene[0], config.views_per_scene[1] + 1))
    if config.rig_jitter:
        source = jitter_rig(rig, count, rng, config.jitter).cameras
    elif count > len(rig.cameras):
        raise ValueError(f"rig {rig.name!r} has {len(rig.cameras)} cameras, {count} source views asked for (use rig jitter for more)")
    else:
        source = rig.cameras[:count]
    target = (rig.workspace_min + rig.workspace_max) / 2 * np.array([1.0, 1.0, 0.0])
    novel = novel_cameras(rig.cameras[0], config.novel_views, target, rng, config.novel)
    height = rig.height_for_width(config.size)
    cameras = tuple(camera.resized(config.size, height) for camera in source + novel)
    return cameras, ("source",) * len(source) + ("novel",) * len(novel)


def build_scene_record(config: GenerateConfig, rig: Rig, index: int) -> SceneRecord:
    """Scene `index` of the data set, rendered (nothing written)."""
    seed = scene_seed(config.seed, index)
    scene = make_scene(seed, config.scene)
    cameras, roles = scene_cameras(config, rig, seed)
    meta = SceneMeta(scene_id(index), seed, cameras, roles, tuple(obj.to_record() for obj in scene.objects), rig.scene_box, rig.frame_id)
    return SceneRecord(meta, render_views(scene, cameras, config.render))


def rerender(dataset_dir: str | Path, meta: SceneMeta, cameras: tuple[Camera, ...]) -> dict[str, ViewImages]:
    """A stored scene seen through other cameras (e.g. another rig's, for evaluation).

    cameras: at the size wanted, e.g. `load_rig(path).resized(W, H).cameras`.
    """
    generator = read_dataset_index(dataset_dir).generator
    if "scene" not in generator or "render" not in generator:
        raise ValueError(f"{Path(dataset_dir) / INDEX_FILE}: generator settings lack 'scene'/'render'; was it made by `slotlifter sim generate`?")
    scene = make_scene(meta.scene_seed, SceneConfig(**generator["scene"]))
    return render_views(scene, cameras, RenderSettings(**generator["render"]))


def generate_dataset(config: GenerateConfig, out_dir: str | Path, progress: bool = True) -> DatasetIndex:
    """Write (or resume) a data set; returns its index."""
    out_dir = Path(out_dir)
    rig = load_rig(config.rig_path)
    index = DatasetIndex((config.size, rig.height_for_width(config.size)), rig.scene_box, split_scene_ids(config), config.settings(), complete=False)
    _check_resumable(out_dir, index)
    write_dataset_index(out_dir, index)
    todo = [i for i in range(config.scenes) if not is_scene_complete(scene_dir(out_dir, scene_id(i)))]
    tasks = [(config, str(out_dir), i) for i in todo]
    bar = tqdm(total=config.scenes, initial=config.scenes - len(todo), desc="scenes", unit="scene", disable=not progress)
    if config.workers <= 1:
        for task in tasks:
            _generate_one(task)
            bar.update()
    else:
        with multiprocessing.get_context("fork").Pool(config.workers) as pool:
            for _ in pool.imap_unordered(_generate_one, tasks, chunksize=4):
                bar.update()
    bar.close()
    finished = DatasetIndex(index.image_size, index.scene_box, index.splits, index.generator, complete=True)
    write_dataset_index(out_dir, finished)
    return finished


def _generate_one(task: tuple[GenerateConfig, str, int]) -> None:
    config, out_dir, index = task
    record = build_scene_record(config, load_rig(config.rig_path), index)
    write_scene(scene_dir(out_dir, record.meta.scene_id), record)


def _check_resumable(out_dir: Path, index: DatasetIndex) -> None:
    if not (out_dir / INDEX_FILE).exists():
        return
    existing = read_dataset_index(out_dir)
    for key in sorted(set(existing.generator) | set(index.generator)):
        if existing.generator.get(key) != index.generator.get(key):
            raise ValueError(
                f"{out_dir / INDEX_FILE}: this directory holds a data set made with other settings "
                f"({key}: {existing.generator.get(key)!r} there, {index.generator.get(key)!r} now); use another --out"
            )
