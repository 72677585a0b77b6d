"""Probe (session 57): the lifting's occlusion test on the MEAN only; the variance stays over every view
that has the point in its image. Patches the model's lifting, then runs tools/refinement_sweep.py with the given args.
The checkpoint must have lifting.occlusion_margin set."""
import runpy
import sys

import torch

import slotlifter_node.model.lifting as lifting
import slotlifter_node.model.slotlifter as slotlifter

_state = {}
_original_views = slotlifter.SlotLifter._lifting_views


def _views(self, samples, points, source):
    _state["unoccluded"] = _original_views(self, samples, points, source).visible
    return samples  # the lifting sees every view; the mean is narrowed below


def _mean_and_variance(values, weights):
    count = weights.sum(dim=1).clamp(min=1.0)
    mean = (weights * values).sum(dim=1) / count
    variance = (weights * (values - mean[:, None]) ** 2).sum(dim=1) / count
    narrow = _state["unoccluded"].to(values.dtype)[..., None]
    narrow_mean = (narrow * values).sum(dim=1) / narrow.sum(dim=1).clamp(min=1.0)
    return torch.cat([narrow_mean, variance], dim=-1)


slotlifter.SlotLifter._lifting_views = _views
lifting._visible_mean_and_variance = _mean_and_variance
sys.argv = ["tools/refinement_sweep.py"] + sys.argv[1:]
runpy.run_path("tools/refinement_sweep.py", run_name="__main__")
