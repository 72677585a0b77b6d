"""Session 61 trial: the table's depth mesh stops at its pixel centres too, half a pixel short of an object's silhouette,
so a novel ray on the table beside an object crosses no patch there and takes the band search's surface (on val 40-59
the seen table within 1.5 px of an object holds 17 % of the squared error, 21.9 dB against 25.1 at the true surface:
`table_error_by_distance.py`). Here a quad the span breaks, with its three deeper corners within the span of each other
(three on the table, one on the object), is read as the triangle of those three where the point lies on their side of
the diagonal; the object's side is left as shipped (session 60: extending the object's rim lost 0.5 dB). The code's
`_patch_offset` replaced, all else as shipped. Per-scene lines for session55/paired_psnr.py.  python THIS CKPT START STOP"""
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import run_trial
import slotlifter_node.model.measured_depth as measured_depth

shipped_offset = measured_depth._patch_offset


def triangle_depth(corner, fx, fy, omitted):
    """corner [4, ...] (TL, TR, BL, BR) -> the depth on the triangle of the other three, and whether (fx, fy) lies in it."""
    tl, tr, bl, br = corner
    if omitted == 3:
        return tl + fx * (tr - tl) + fy * (bl - tl), fx + fy <= 1
    if omitted == 0:
        return br + (1 - fx) * (bl - br) + (1 - fy) * (tr - br), fx + fy >= 1
    if omitted == 1:
        return tl + fy * (bl - tl) + fx * (br - bl), fy >= fx
    return tl + fx * (tr - tl) + fy * (br - tr), fy <= fx


def far_triangle_offset(points, source, span):
    behind, on_patch, surface = shipped_offset(points, source, span)
    corner, fx, fy, inside, z = measured_depth.quad_corners(points, source)
    corner = torch.stack(corner)
    nearest = corner.nan_to_num(float("inf")).argmin(dim=0)
    for omitted in range(4):
        others = corner[[i for i in range(4) if i != omitted]]
        low, high = others.aminmax(dim=0)
        joined = low.isfinite() & high.isfinite() & (high <= (1.0 + span) * low)
        on_far_side = corner[omitted] < low / (1.0 + span)  # the omitted corner lies in front: an object's rim
        value, within = triangle_depth(corner, fx, fy, omitted)
        use = inside & ~on_patch & joined & on_far_side & (nearest == omitted) & within
        surface = torch.where(use, value, surface)
        on_patch = on_patch | use
    return z - surface, on_patch, surface.masked_fill(~on_patch, 0.0)


measured_depth._patch_offset = far_triangle_offset
run_trial("far-triangle", Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))
