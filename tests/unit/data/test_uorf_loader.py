"""The uORF-format loader, on a tiny fixture in that format written here."""

import cv2
import numpy as np
import pytest
import torch

from slotlifter_node.config import DataConfig
from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
from slotlifter_node.data.format import DatasetFormatError
from slotlifter_node.data.uorf import UorfScenes, mask_to_instance, uorf_intrinsics
from slotlifter_node.geometry.camera import look_at
from slotlifter_node.geometry.conventions import opencv_to_opengl_pose

SIZE = 16
DATA = DataConfig(image_size=(SIZE, SIZE), num_source_views=1, near=6 / 7, far=20 / 7)


def _write_scene(folder, scene: int, views: int, with_masks: bool):
    """Cameras on a circle of radius 10 (uORF units) looking at the origin, OpenGL poses."""
    for view in range(views):
        angle = 2 * np.pi * view / views
        eye = np.array([10 * np.cos(angle), 10 * np.sin(angle), 6.0])
        stem = folder / f"{scene * views + view:05d}_sc{scene:04d}_az{view:02d}"
        np.savetxt(f"{stem}_RT.txt", opencv_to_opengl_pose(look_at(eye, np.zeros(3))))
        image = np.full((SIZE, SIZE, 3), 40 * (view + 1), np.uint8)
        cv2.imwrite(f"{stem}.png", image)
        if with_masks:
            mask = np.full((SIZE, SIZE), 30, np.uint8)  # background grey 30
            mask[4:8, 4:8] = 200
            mask[10:14, 2:6] = 90
            cv2.imwrite(f"{stem}_mask.png", cv2.cvtColor(mask, cv2.COLOR_GRAY2BGR))


@pytest.fixture
def uorf_root(tmp_path):
    (tmp_path / "toy_train").mkdir()
    (tmp_path / "toy_test").mkdir()
    for scene in range(4):
        _write_scene(tmp_path / "toy_train", scene, views=3, with_masks=False)
    _write_scene(tmp_path / "toy_test", 7, views=3, with_masks=True)
    return tmp_path


def test_scenes_splits_and_cameras(uorf_root):
    train, val, test = (UorfScenes(uorf_root, split) for split in ("train", "val", "test"))
    assert (len(train), len(val), len(test)) == (3, 1, 1)  # no val folder: the last training scene
    meta = test.meta(0)
    assert meta.scene_id == "0007" and meta.roles == ("source", "novel", "novel")
    camera = meta.cameras[1]
    assert np.allclose(camera.K, uorf_intrinsics(SIZE, SIZE))
    assert camera.K[0, 0] == pytest.approx(350 / 320 * SIZE)
    # the OpenGL pose came back as the OpenCV camera looking at the origin, at distance ~11.7
    assert np.allclose(camera.cam_to_world, look_at(camera.center, np.zeros(3)))
    assert np.linalg.norm(camera.center) == pytest.approx(np.sqrt(136))


def test_masks_become_instance_ids():
    mask = np.full((8, 8), 30, np.uint8)
    mask[1:3, 1:3] = 200
    mask[4:6, 4:6] = 90
    instance = mask_to_instance(mask)
    assert instance[0, 0] == 0 and instance[1, 1] == 2 and instance[4, 4] == 1
    assert set(np.unique(instance)) == {0, 1, 2}


def test_dataset_maps_uorf_units_to_model_units(uorf_root):
    dataset = SceneRayDataset(open_scenes(uorf_root, "test", num_source_views=1), DATA, ray_batch=20)
    sample = dataset[(0, 0)]
    assert sample.source.images.shape == (1, 3, SIZE, SIZE)
    # positions divided by uORF's scale 7
    assert sample.source.cam_to_world[0, :3, 3].norm().item() == pytest.approx(np.sqrt(136) / 7, rel=1e-5)
    assert torch.isnan(sample.target.depth).all()
    scene = dataset.full_scene(0)
    assert set(scene.views[0].target.instance.tolist()) == {0, 1, 2}


def test_bad_pose_file_and_missing_split_fail_clearly(uorf_root):
    (uorf_root / "toy_test" / "00021_sc0007_az00_RT.txt").write_text("1 2 3\n4 5 6\n")
    with pytest.raises(DatasetFormatError, match=r"00021_sc0007_az00_RT.txt: expected a finite 4x4 matrix"):
        UorfScenes(uorf_root, "test").meta(0)
    with pytest.raises(DatasetFormatError, match="no uORF split folder 'train'"):
        UorfScenes(uorf_root / "toy_test", "train")
