"""tools/compare_reports.py: paired per-scene comparison of two eval reports, worked by hand."""

import pytest

from tool_modules import load_tool  # tests/unit/training/

compare = load_tool("compare_reports")


def _report(scenes: dict[str, list]) -> dict:
    return {"scenes": [{"scene_id": scene, "fg_ari": values} for scene, values in scenes.items()]}


def test_scene_means_average_each_scenes_scored_images_and_skip_unscored_scenes():
    report = _report({"a": [0.2, None, 0.4], "b": [None], "c": [1.0]})
    assert compare.scene_means(report, "fg_ari") == pytest.approx({"a": 0.3, "c": 1.0})


def test_table_leaves_out_metrics_no_shared_scene_scored():
    table = compare.comparison_table(_report({"x": [0.5]}), _report({"x": [0.75]}), ("fg_ari", "psnr"))
    assert "| fg_ari | 1 | 0.500 | 0.750 | +0.250 (0.000) | 1 |" in table
    assert "psnr" not in table


def test_one_report_against_itself_pairs_another_metric_of_b():
    report = {"scenes": [{"scene_id": "x", "fg_ari": [0.5], "refined_fg_ari": [0.9]}, {"scene_id": "y", "fg_ari": [0.7], "refined_fg_ari": [0.6]}]}
    table = compare.comparison_table(report, report, ("fg_ari",), ("refined_fg_ari",))
    assert "| fg_ari / refined_fg_ari | 2 | 0.600 | 0.750 | +0.150 (0.250) | 1 |" in table
    with pytest.raises(ValueError, match="names 2 metrics for the 1"):
        compare.comparison_table(report, report, ("fg_ari",), ("refined_fg_ari", "psnr"))
