"""Session 61: `slotlifter eval --surface-masks` (the slot field read at the measured surface, session 35) with the novel
views' surface search set as the colour's (decoder.surface_search of the shipped file: the depth mesh's crossing,
sessions 59-60) instead of SurfaceMasks' default, another locality-box floor, no box, or the novel views left on whole
rays (the source views read at their own camera's depth).
python THIS CKPT DATA SPLIT OUT VARIANT [FLOOR]
VARIANT: default | colour-search | colour-search-no-mesh | whole-rays | sources-only (default search, novel views on whole rays)
FLOOR: SurfaceMasks.box_floor in model units (the table top at -0.3833, the training's 1 cm floor -0.35); nobox: no box"""
import sys
from dataclasses import replace
from pathlib import Path
import torch
import slotlifter_node.training.evaluate as evaluation
from slotlifter_node.perception.surface_masks import SurfaceMasks
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import EvalOptions, evaluate

torch.set_flush_denormal(True)
checkpoint, data, split, out, variant = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3], Path(sys.argv[4]), sys.argv[5]
floor = sys.argv[6] if len(sys.argv) > 6 else None
colour_search = load_checkpoint(Path("models/slotlifter-tabletop.pt"))[1].model.decoder.surface_search
search = {"default": SurfaceMasks().search, "colour-search": colour_search, "colour-search-no-mesh": replace(colour_search, mesh_span=None),
          "whole-rays": None, "sources-only": SurfaceMasks().search}[variant]
box = {} if floor is None else {"locality_box": False} if floor == "nobox" else {"box_floor": float(floor)}
masks = None if search is None else SurfaceMasks(search=search, **box)
if variant == "sources-only":
    measured, at_surface = evaluation.measured_distance, evaluation.at_measured_surface
    evaluation.measured_distance = lambda view, p, source, search: (
        measured(view, p, source, search) if view.role == "source" else (torch.zeros(p.depth.size), torch.zeros(p.depth.size, dtype=torch.bool)))
    evaluation.at_measured_surface = lambda renderer, encoding, view, p, *rest: p if view.role == "novel" else at_surface(renderer, encoding, view, p, *rest)
report = evaluate(EvalOptions(checkpoint=checkpoint, data=data, split=split, out=out, points_per_ray=64, source_colour=False,
                              surface_masks=masks, resume=True))
print(variant, floor, {k: round(v, 4) for k, v in vars(report.summary).items() if isinstance(v, float)})
