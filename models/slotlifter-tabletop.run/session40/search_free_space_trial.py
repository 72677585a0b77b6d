"""Session 40 trial: the measured-surface search's test that no view saw through a candidate, made without the
3x3 min filter (which shields silhouettes from carving, and so keeps the search's false hits beside objects).
python THIS MARGIN [tools/psnr_ceiling.py arguments]   (the decoder's carving is unchanged)"""
import sys
sys.path.insert(0, "tools")
import psnr_ceiling
import slotlifter_node.model.measured_depth as md
from slotlifter_node.model.lifting import sample_maps

MARGIN = float(sys.argv.pop(1))


def seen_through(points, source, margin):
    """[B, N] bool: some view measured (bilinear, no filter) a surface more than MARGIN beyond the point."""
    (measured,), visible, z = sample_maps(points, source, [source.depth[:, :, None]])
    return (visible & (z < measured[..., 0] - MARGIN)).any(dim=1)  # NaN compares False: no measurement, no carving


md.measured_free_space = seen_through
psnr_ceiling.main()
