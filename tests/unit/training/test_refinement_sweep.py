"""tools/refinement_sweep.py: how a --variant's settings are read."""

import importlib.util
import sys
from pathlib import Path

import pytest

from slotlifter_node.perception.mask_refinement import MaskRefinement

_PATH = Path(__file__).resolve().parents[3] / "tools" / "refinement_sweep.py"
_SPEC = importlib.util.spec_from_file_location("refinement_sweep", _PATH)
refinement_sweep = importlib.util.module_from_spec(_SPEC)
sys.modules["refinement_sweep"] = refinement_sweep  # dataclasses look their module up there
_SPEC.loader.exec_module(refinement_sweep)


def test_a_variant_sets_its_fields_with_their_types_and_keeps_the_other_defaults():
    name, refinement = refinement_sweep.parse_variant(["rendered", "measured_surfaces=False", "surface_tolerance=0.01", "iterations=2"])
    assert name == "rendered"
    assert refinement.measured_surfaces is False  # the string "False" is not taken as true
    assert refinement.surface_tolerance == 0.01 and refinement.iterations == 2 and isinstance(refinement.iterations, int)
    assert refinement.colour_sigma == MaskRefinement().colour_sigma


def test_a_variant_naming_no_field_of_the_refinement_is_refused():
    with pytest.raises(SystemExit, match="no field 'surface_tol'"):
        refinement_sweep.parse_variant(["typo", "surface_tol=0.01"])
