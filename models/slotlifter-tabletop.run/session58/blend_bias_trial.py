"""Session 58 trial: novel-view PSNR by region of a file whose colour blending (decoder.ColourBlending) adds
k (c - 1) to each view's logit, c the cosine between the target ray and the view's ray to the point: a zero-shot push
towards the view that looks along the ray, on top of what the blend learned. python THIS CKPT START STOP "k;k;..." """
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.decoder as dec
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

data = Path("data/tabletop-64")
checkpoint, start, stop = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
renderer = ModelRenderer(checkpoint, data, "val")
bias = {"k": 0.0}
original_score = dec.ColourBlending.forward


class BiasedScore(torch.nn.Module):
    """The blend's view scorer plus k (c - 1): the cosine is the scorer's last input."""

    def __init__(self, score):
        super().__init__()
        self.score = score

    def forward(self, per_view):
        return self.score(per_view) + bias["k"] * (per_view[..., -1:] - 1.0)


def forward(self, x, views, colour):
    if bias["k"] == 0.0:
        return original_score(self, x, views, colour)
    score = self.view_score
    self.view_score = BiasedScore(score)
    try:
        return original_score(self, x, views, colour)
    finally:
        self.view_score = score


dec.ColourBlending.forward = forward
variants = {"as shipped": 0.0} | {f"k {k}": float(k) for k in sys.argv[4].split(";")}
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
ids = read_dataset_index(data).splits["val"]
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, k in variants.items():
        bias["k"] = k
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
        print(name, ids[index], round(scores[name]["model_psnr"][-1], 3), flush=True)
print_trial_means(scores, start, stop)
