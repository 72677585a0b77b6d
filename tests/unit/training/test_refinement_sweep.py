"""tools/refinement_sweep.py: how a --variant's settings are read, and how two checkpoints' scores pair."""

import pytest

from slotlifter_node.perception.mask_refinement import MaskRefinement
from slotlifter_node.perception.surface_masks import SurfaceMasks

from tool_modules import load_tool  # tests/unit/training/

refinement_sweep = load_tool("refinement_sweep")


def test_a_variant_sets_its_fields_with_their_types_and_keeps_the_other_defaults():
    name, refinement = refinement_sweep.parse_settings(MaskRefinement, "--variant", ["rendered", "measured_surfaces=False", "surface_tolerance=0.01", "iterations=2"])
    assert name == "rendered"
    assert refinement.measured_surfaces is False  # the string "False" is not taken as true
    assert refinement.surface_tolerance == 0.01 and refinement.iterations == 2 and isinstance(refinement.iterations, int)
    assert refinement.colour_sigma == MaskRefinement().colour_sigma


def test_a_variant_naming_no_field_of_the_refinement_is_refused():
    with pytest.raises(SystemExit, match="no field 'surface_tol'"):
        refinement_sweep.parse_settings(MaskRefinement, "--variant", ["typo", "surface_tol=0.01"])


def test_a_surface_setting_fills_an_optional_field_with_a_number_or_none():
    _, narrow = refinement_sweep.parse_settings(SurfaceMasks, "--surface", ["narrow", "half_width=0.02", "box_floor=-0.37", "points=8"])
    assert narrow.half_width == 0.02 and narrow.box_floor == -0.37 and narrow.points == 8 and isinstance(narrow.points, int)
    _, unboxed = refinement_sweep.parse_settings(SurfaceMasks, "--surface", ["unboxed", "locality_box=False", "box_floor=None"])
    assert unboxed.locality_box is False and unboxed.box_floor is None


def _scene(fg_ari: list[float], nv_fg_ari: list[float]) -> list:
    """A scene's (source, novel) (FG-ARI, ARI, mIoU) lists, ARI and mIoU 0.5 for every view."""
    return [[fg_ari, [0.5] * len(fg_ari), [0.5] * len(fg_ari)], [nv_fg_ari, [0.5] * len(nv_fg_ari), [0.5] * len(nv_fg_ari)]]


def test_paired_rows_subtract_the_base_scene_by_scene_over_the_settings_both_hold():
    base = {"own masks": [_scene([0.4, 0.6], [0.5]), _scene([0.8], [0.7])], "only in base": [_scene([0.1], [0.1])]}
    other = {"own masks": [_scene([0.6, 0.8], [0.6]), _scene([0.7], [0.7])], "only in other": [_scene([0.1], [0.1])]}
    (row,) = refinement_sweep.paired_rows(base, other)
    # FG-ARI: scene means 0.5 -> 0.7 and 0.8 -> 0.7, differences +0.2 and -0.1: mean +0.05, standard error 0.15
    assert row.startswith("| own masks | +0.050 (0.150, 1) | +0.000 (0.000, 0) | +0.000 (0.000, 0) | +0.050 (0.050, 1) |")


def test_paired_rows_refuse_settings_over_different_scenes():
    with pytest.raises(ValueError, match="'own masks': 1 scenes against 2"):
        refinement_sweep.paired_rows({"own masks": [_scene([0.5], [0.5])] * 2}, {"own masks": [_scene([0.5], [0.5])]})
