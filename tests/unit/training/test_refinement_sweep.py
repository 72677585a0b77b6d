"""tools/refinement_sweep.py: how a --variant's settings are read."""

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
