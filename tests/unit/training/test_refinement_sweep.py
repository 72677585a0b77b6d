"""tools/refinement_sweep.py: how a --variant's settings are read."""

import pytest

from slotlifter_node.perception.mask_refinement import MaskRefinement

from tool_modules import load_tool  # tests/unit/training/

refinement_sweep = load_tool("refinement_sweep")


def test_a_variant_sets_its_fields_with_their_types_and_keeps_the_other_defaults():
    name, refinement = refinement_sweep.parse_variant(["rendered", "measured_surfaces=False", "surface_tolerance=0.01", "iterations=2"])
    assert name == "rendered"
    assert refinement.measured_surfaces is False  # the string "False" is not taken as true
    assert refinement.surface_tolerance == 0.01 and refinement.iterations == 2 and isinstance(refinement.iterations, int)
    assert refinement.colour_sigma == MaskRefinement().colour_sigma


def test_a_variant_naming_no_field_of_the_refinement_is_refused():
    with pytest.raises(SystemExit, match="no field 'surface_tol'"):
        refinement_sweep.parse_variant(["typo", "surface_tol=0.01"])
