"""`slotlifter eval`: score a checkpoint on a data split (optionally through another rig)."""

from __future__ import annotations

from dataclasses import asdict
from functools import partial
from pathlib import Path


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("eval", help="PSNR, SSIM, (NV-)ARI, (NV-)FG-ARI, mIoU of a checkpoint on a split")
    parser.add_argument("--checkpoint", required=True, type=Path)
    parser.add_argument("--data", required=True, type=Path, help="data set folder (ours or uORF-format)")
    parser.add_argument("--split", default="test", choices=("train", "val", "test"), help="(default: %(default)s; select models on val, never test)")
    parser.add_argument("--rig", type=Path, default=None, help="render the scenes' objects through this rig file instead (simulated data sets only)")
    parser.add_argument("--out", type=Path, default=None, help="folder for report.json and a PNG panel per scene")
    parser.add_argument("--scenes", type=int, default=None, help="only the first N scenes of the split")
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    parser.add_argument("--chunk-size", type=int, default=4096, help="rays rendered at once (memory bound)")
    parser.add_argument(
        "--refine-masks", action="store_true",
        help="also score the source views after snapping their slot probabilities to the camera image, and novel views "
        "with those refined masks carried over to the surface the source views' measured depth puts there (the rendered "
        "depth where they have none) (refined_* metrics)",
    )
    parser.add_argument(
        "--surface-masks", nargs="?", const="all", choices=("all", "sources"), default=None,
        help="read the slot probabilities on a short segment around the surface the source views' measured depth "
        "puts along each ray, inside the training's locality box, instead of along the whole ray (needs depth; "
        "before any --refine-masks): of every view (all, the default), or of the source views only, at their own "
        "camera's depth (sources; the novel views stay on whole rays)",
    )
    parser.add_argument(
        "--surface-box-floor", type=float, default=None,
        help="with --surface-masks: the locality box's floor in model units (default: the training's; the model card "
        "says which its numbers used)",
    )
    parser.add_argument(
        "--points-per-ray", type=int, default=None,
        help="samples per ray when rendering (default: the checkpoint's own; the model card says which its numbers used)",
    )
    parser.add_argument(
        "--no-source-colour", dest="source_colour", action="store_false",
        help="render the source views without colour: no metric reads it, their panel rows show black for the render; "
        "faster, most with decoder.separate_appearance",
    )
    parser.add_argument(
        "--resume", action="store_true",
        help="continue the report.json an interrupted evaluation left in --out (the same checkpoint, data and options)",
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    from slotlifter_node.perception.mask_refinement import MaskRefinement
    from slotlifter_node.perception.surface_masks import SurfaceMasks
    from slotlifter_node.training.evaluate import EvalOptions, evaluate

    if args.surface_box_floor is not None and args.surface_masks is None:
        raise SystemExit("slotlifter eval: --surface-box-floor sets the box of --surface-masks; give --surface-masks too")
    render = None
    if args.rig is not None:
        # re-rendering a stored scene through another rig is the simulator's job
        from slotlifter_sim.generate import rerender

        render = partial(rerender, args.data)
    options = EvalOptions(
        checkpoint=args.checkpoint,
        data=args.data,
        split=args.split,
        rig=args.rig,
        out=args.out,
        scenes=args.scenes,
        device=args.device,
        chunk_size=args.chunk_size,
        refinement=MaskRefinement() if args.refine_masks else None,
        points_per_ray=args.points_per_ray,
        surface_masks=None if args.surface_masks is None else SurfaceMasks(box_floor=args.surface_box_floor, novel_views=args.surface_masks == "all"),
        source_colour=args.source_colour,
        resume=args.resume,
    )
    report = evaluate(options, render)
    for name, value in asdict(report.summary).items():
        print(f"{name:14s} {'n/a' if value is None else f'{value:.4f}'}")
    if args.out is not None:
        print(f"report: {args.out / 'report.json'}")
    return 0
