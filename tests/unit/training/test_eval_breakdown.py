"""tools/eval_breakdown.py: image facts on hand-made instance images, and grouping a report's
scores on a real generated data set."""

import math

import numpy as np
import pytest
from slotlifter_sim.config import GenerateConfig
from slotlifter_sim.generate import generate_dataset

from slotlifter_node.data.format import (
    read_dataset_index,
    read_scene_meta,
    read_view,
    scene_dir,
)

from tool_modules import load_tool  # tests/unit/training/

breakdown = load_tool("eval_breakdown")


def test_image_facts_counts_objects_touching_and_areas():
    instance = np.zeros((8, 8), np.uint8)
    instance[0:2, 0:2] = 1  # 4 px, diagonal neighbour of object 2
    instance[2:5, 2:5] = 2  # 9 px
    instance[6:8, 6:7] = 3  # 2 px, two background pixels away from object 2
    facts = breakdown.image_facts(instance)
    assert facts == breakdown.ImageFacts(visible_objects=3, touching_objects=2, smallest_object_px=2, foreground_px=15)
    assert breakdown.image_facts(np.zeros((4, 4), np.uint8)) == breakdown.ImageFacts(0, 0, 0, 0)


def test_grouped_means_bins_and_averages():
    facts = [breakdown.ImageFacts(n, 0, 50, 500) for n in (2, 2, 3)]
    means = breakdown.grouped_means(list(zip(facts, [0.2, 0.6, 0.9])), lambda f: f.visible_objects)
    assert list(means) == [2, 3]
    assert means[2][0] == 2 and means[2][1] == pytest.approx(0.4)
    assert means[3] == (1, pytest.approx(0.9))


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    generate_dataset(GenerateConfig(rig_path="calibration/rigs/sim-tabletop-4cam.yaml", scenes=3, size=32, novel_views=2,
                                    workers=1, val_scenes=1, test_scenes=1), out, progress=False)
    return out


def _report(data_dir, scores_for):
    scene_id = read_dataset_index(data_dir).splits["test"][0]
    return {"rig": None, "refinement": None, "scenes": [{"scene_id": scene_id, "fg_ari": scores_for(4), "nv_fg_ari": scores_for(2)}]}, scene_id


def test_scored_images_pairs_each_view_with_its_ground_truth(data_dir):
    report, scene_id = _report(data_dir, lambda n: [0.1 * (i + 1) for i in range(n - 1)] + [math.nan])
    pairs = breakdown.scored_images(report, data_dir, novel=False)
    directory = scene_dir(data_dir, scene_id)
    cameras = read_scene_meta(directory, with_meshes=False).source_cameras
    assert [score for _, score in pairs] == pytest.approx([0.1, 0.2, 0.3])  # the NaN image is left out
    assert pairs[1][0] == breakdown.image_facts(read_view(directory, cameras[1]).instance)
    assert len(breakdown.scored_images(report, data_dir, novel=True)) == 1


def test_scored_images_refuses_reports_it_cannot_match(data_dir):
    report, scene_id = _report(data_dir, lambda n: [0.5] * (n + 1))
    with pytest.raises(ValueError, match=f"scene {scene_id}: report has 5 fg_ari scores, the data set 4 source views"):
        breakdown.scored_images(report, data_dir, novel=False)
    with pytest.raises(ValueError, match="--rig"):
        breakdown.scored_images({**report, "rig": "calibration/rigs/sim-tabletop-3cam.yaml"}, data_dir, novel=False)


def test_scored_images_reads_the_snapped_scores_of_a_refined_report(data_dir):
    report, _ = _report(data_dir, lambda n: [0.5] * n)
    with pytest.raises(ValueError, match="--refine-masks"):
        breakdown.scored_images(report, data_dir, novel=False, refined=True)
    scene = report["scenes"][0]
    refined = {**report, "refinement": {}, "scenes": [{**scene, "refined_fg_ari": [0.9, 0.8, 0.7, 0.6], "refined_nv_fg_ari": [0.4, 0.3]}]}
    assert [score for _, score in breakdown.scored_images(refined, data_dir, novel=False, refined=True)] == pytest.approx([0.9, 0.8, 0.7, 0.6])
    assert [score for _, score in breakdown.scored_images(refined, data_dir, novel=True, refined=True)] == pytest.approx([0.4, 0.3])
    assert [score for _, score in breakdown.scored_images(refined, data_dir, novel=False)] == pytest.approx([0.5] * 4)
