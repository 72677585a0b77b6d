"""tools/object_merges.py: per-object outcomes on hand-made label images, and a pseudo-label folder
scored against the real simulator's instance ids."""

import numpy as np
import pytest
from tiny_model import generate_tiny_dataset
from tool_modules import load_tool  # tests/unit/training/

from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
from slotlifter_node.data.pseudo_label_files import write_scene_labels
from slotlifter_node.model.presets import load_preset

object_merges = load_tool("object_merges")


def _instance() -> np.ndarray:
    instance = np.zeros((8, 10), np.int64)
    instance[1:7, 1:5] = 1  # 24 px
    instance[1:3, 6:8] = 2  # 4 px, apart from object 1
    instance[5:7, 6:8] = 3  # 4 px
    return instance


def test_outcomes_tell_found_merged_and_lost_objects_apart():
    instance = _instance()
    segmentation = instance.copy()
    segmentation[1:3, 6:8] = 1  # object 2 carries object 1's segment
    segmentation[5:7, 6:8] = 0  # object 3 went to the background
    # segment 1 covers objects 1 and 2 (28 px): IoU 24/28 with object 1, 4/28 with object 2
    assert object_merges.object_outcomes(segmentation, instance) == [(24, 24 / 28, False, False), (4, 4 / 28, True, False), (4, 0.0, False, True)]


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return generate_tiny_dataset(tmp_path_factory.mktemp("data"))


def _write_instance_labels(data_dir, folder, merge=False):
    """The train scene's instance ids as its labels (objects 1 and 2 given one id when `merge`)."""
    dataset = SceneRayDataset(open_scenes(data_dir, "train"), load_preset("tabletop-small").data, ray_batch=1)
    scene = dataset.full_scene(0)
    labels = {}
    for view in scene.views:
        instance = view.target.instance.reshape(view.height, view.width).numpy()
        labels[view.name] = np.where(merge & (instance == 2), 1, instance).astype(np.uint8)
    write_scene_labels(folder, scene.scene_id, labels)


def test_labels_equal_to_the_instance_ids_find_every_object(data_dir, tmp_path):
    _write_instance_labels(data_dir, tmp_path)
    outcomes = object_merges.label_outcomes(tmp_path, data_dir, scenes=5)
    rows = [row for role in ("source", "novel") for row in outcomes[(role, "labels")]]
    assert rows and all(iou == 1.0 and not merged and not lost for _, iou, merged, lost in rows)


def test_labels_that_join_two_objects_count_a_merge(data_dir, tmp_path):
    _write_instance_labels(data_dir, tmp_path, merge=True)
    outcomes = object_merges.label_outcomes(tmp_path, data_dir, scenes=1)
    assert any(merged for _, _, merged, _ in outcomes[("source", "labels")])
    assert "| source | labels |" in object_merges.report("labels", outcomes)
