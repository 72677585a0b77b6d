"""Session 61: scores the colour's mix with the source pixels (decoder.surface_source_mean, view weighting k) with the
source colours read bilinearly ("colours", as shipped) or bicubically ("bicubic"), from cache_bicubic.py's caches, by
region, paired against the shipped mix (bilinear, share 0.5, k 2), with tools/colour_mix_cache.py.
python THIS "read,share,k;..." CACHE.pt [CACHE.pt ...]"""
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from colour_mix_cache import print_scores, score_variants, weighted_mean

SHIPPED = ("colours", 0.5, 2.0)
cache = [entry for path in sys.argv[2:] for entry in torch.load(path)]
settings = {"as shipped": SHIPPED} | {v: (v.split(",")[0], *(float(x) for x in v.split(",")[1:])) for v in sys.argv[1].split(";")}


def mix(read, share, k):
    def rgb(entry):
        final = entry["rgb"].reshape(-1, 3).double()
        mixed = entry["found"] & entry["seen"].any(0)
        shipped_mean = weighted_mean(entry["colours"], entry["seen"], entry["cosine"], SHIPPED[2]).double()
        base = (final - SHIPPED[1] * shipped_mean) / (1 - SHIPPED[1])  # the model's own colour at the surface
        mean = weighted_mean(entry[read], entry["seen"], entry["cosine"], k).double()
        return torch.where(mixed[:, None], base + share * (mean - base), final)
    return rgb


scores = score_variants(cache, {name: mix(*setting) for name, setting in settings.items()}, Path("data/tabletop-64"))
print(f"{len(scores['as shipped']['all'])} val scenes; variant = read,share,k; PSNR per image, then per scene")
print_scores(scores, "as shipped")
