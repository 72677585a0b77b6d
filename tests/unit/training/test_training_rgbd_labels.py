"""Pseudo-labels from RGB-D region growing: a hand-made depth image, scenes of the real simulator,
and the label job and CLI that write them (no model)."""

import numpy as np
import pytest
from tiny_model import TINY_RIG

from slotlifter_node.cli.main import main as slotlifter_cli
from slotlifter_node.data.datasets import open_scenes
from slotlifter_node.data.pseudo_label_files import read_scene_labels
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.training.metrics import foreground_ari
from slotlifter_node.training.pseudo_labels import make_rgbd_pseudo_labels
from slotlifter_node.training.rgbd_labels import RgbdSegmentation, segment_rgbd

RED, GREEN = (200, 30, 30), (30, 200, 30)


def _camera_above_table() -> Camera:
    """64x64, 1 m above the table, looking straight down (OpenCV: z forward, so the optical axis is world -z)."""
    pose = np.diag([1.0, -1.0, -1.0, 1.0])
    pose[2, 3] = 1.0
    return Camera("top", 64, 64, np.array([[64.0, 0, 32], [0, 64.0, 32], [0, 0, 1]]), pose)


def _two_touching_blocks(left_colour, right_colour) -> tuple[np.ndarray, np.ndarray]:
    """A 5 cm tall block of 20x10 pixels per colour, side by side, on a grey table."""
    image = np.full((64, 64, 3), 128, np.uint8)
    depth = np.ones((64, 64), np.float32)
    depth[20:40, 12:32], image[20:40, 12:32] = 0.95, left_colour
    depth[20:40, 32:52], image[20:40, 32:52] = 0.95, right_colour
    return image, depth


def test_touching_blocks_part_where_their_colour_changes():
    image, depth = _two_touching_blocks(RED, GREEN)
    (labels,) = segment_rgbd([_camera_above_table()], [image], [depth], RgbdSegmentation())
    assert labels.dtype == np.uint8 and labels.shape == (64, 64)
    left, right = np.unique(labels[20:40, 12:32]), np.unique(labels[20:40, 32:52])
    assert len(left) == len(right) == 1 and {left[0], right[0]} == {1, 2}  # one segment each, equal in size
    assert (labels[depth == 1.0] == 0).all()  # the table is background


def test_touching_blocks_of_one_colour_stay_one_segment():
    image, depth = _two_touching_blocks(RED, RED)
    (labels,) = segment_rgbd([_camera_above_table()], [image], [depth], RgbdSegmentation())
    assert set(np.unique(labels)) == {0, 1}


def test_segments_under_the_minimum_size_and_pixels_without_depth_are_background():
    image, depth = _two_touching_blocks(RED, GREEN)
    depth[20:40, 32:52] = np.nan  # the green block was not measured
    depth[50, 50], image[50, 50] = 0.9, GREEN  # a one-pixel speck
    (labels,) = segment_rgbd([_camera_above_table()], [image], [depth], RgbdSegmentation())
    assert set(np.unique(labels)) == {0, 1} and (labels[20:40, 12:32] == 1).all()


def test_an_image_and_a_depth_of_different_sizes_are_refused():
    image, depth = _two_touching_blocks(RED, GREEN)
    with pytest.raises(ValueError, match="camera 'top'.*differ in size"):
        segment_rgbd([_camera_above_table()], [image], [depth[:32]], RgbdSegmentation())


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    """Two simulated 64x64 training scenes of the tabletop rig (one val and one test scene besides)."""
    from slotlifter_sim.config import GenerateConfig
    from slotlifter_sim.generate import generate_dataset

    out = tmp_path_factory.mktemp("data64")
    generate_dataset(GenerateConfig(rig_path=TINY_RIG, scenes=4, size=64, novel_views=2, workers=1, val_scenes=1, test_scenes=1), out, progress=False)
    return out


@pytest.fixture(scope="module")
def labels_dir(data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("rgbd-labels")
    assert make_rgbd_pseudo_labels("tabletop-small", data_dir, out, roles=("source", "novel")) == 2
    return out


def test_simulated_scenes_are_segmented_close_to_their_instances(data_dir, labels_dir):
    scenes = open_scenes(data_dir, "train")
    scores = []
    for index in range(len(scenes)):
        meta = scenes.meta(index)
        labels = read_scene_labels(labels_dir, meta.scene_id)
        assert sorted(labels) == sorted(camera.name for camera in meta.cameras)
        for camera in meta.cameras:
            score = foreground_ari(scenes.view(index, camera).instance, labels[camera.name])
            scores += [] if score is None else [score]
    assert np.mean(scores) > 0.85  # 0.94 over 270 scenes of the 64x64 data (model card, session 28)


def test_an_object_keeps_its_segment_id_in_every_camera(data_dir, labels_dir):
    scenes = open_scenes(data_dir, "train")
    meta = scenes.meta(0)
    labels = read_scene_labels(labels_dir, meta.scene_id)
    agreeing = total = 0
    for obj in meta.objects:
        ids = []
        for camera in meta.cameras:
            pixels = scenes.view(0, camera).instance == obj.object_id
            if pixels.sum() >= 30:
                ids.append(np.bincount(labels[camera.name][pixels]).argmax())
        if len(ids) > 1:
            total += 1
            agreeing += len(set(ids)) == 1
    assert total > 0 and agreeing / total > 0.8


def test_a_resumed_job_skips_labelled_scenes_and_other_settings_are_refused(data_dir, labels_dir):
    assert make_rgbd_pseudo_labels("tabletop-small", data_dir, labels_dir, roles=("source", "novel")) == 0
    with pytest.raises(ValueError, match="holds pseudo-labels made with"):
        make_rgbd_pseudo_labels("tabletop-small", data_dir, labels_dir, segmentation=RgbdSegmentation(link_distance=0.01))


def test_the_cli_labels_with_rgbd_and_needs_one_source(data_dir, tmp_path, capsys):
    args = ["pseudo-labels", "--rgbd", "tabletop-small", "--data", str(data_dir), "--out", str(tmp_path), "--split", "val"]
    assert slotlifter_cli(args) == 0
    assert "labelled 1 scenes" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        slotlifter_cli(["pseudo-labels", "--data", str(data_dir), "--out", str(tmp_path)])
