"""Choose the `SegmentConfig` defaults (slots + measured geometry) on tuning scenes.

    python benchmarks/tune_segments.py [--scenes 6] [--dataset-seed 100]

The scenes come from a dataset seed that neither training (small seeds) nor the quality
benchmark (90210) uses, so that the defaults are not fitted to the scenes they are reported on.
Each row is one `SegmentConfig` change from the defaults (`field=value`, several with commas);
the RANSAC+DBSCAN baseline and the slots-only pipeline are scored beside them. Writes
`benchmarks/results/tune_segments.md`.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from perception_quality import ROOT, quality_table, score_held_out_scenes, set_up

from slotlifter_node.perception import Perception, PerceptionConfig
from slotlifter_node.perception.baseline import BaselineConfig, ClusteringBaseline

DEFAULT_VARIANTS = [
    "",
    "min_slot_share=0.3",
    "min_slot_share=0.5",
    "same_colour_distance=0",
    "same_colour_distance=0.03",
    "vote_radius=0",
    "attach_radius=0",
]


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    model, preset, _, rig = set_up(args)
    base = PerceptionConfig(render_size=(args.render_size, args.render_size))
    methods = {
        "RANSAC+DBSCAN (GT depth)": lambda: ClusteringBaseline(BaselineConfig(), rig.scene_box),
        "slots only (depth_segments off)": lambda: Perception(model, preset, dataclasses.replace(base, depth_segments=False), rig),
    }
    for variant in args.variants:
        config = dataclasses.replace(base, segments=dataclasses.replace(base.segments, **parse_variant(variant)))
        methods[f"segments {variant or 'defaults'}"] = lambda config=config: Perception(model, preset, config, rig)
    quality = {name: score_held_out_scenes(make(), rig, args.scenes, name, args.dataset_seed) for name, make in methods.items()}
    report = "\n".join([
        "# Tuning the segment defaults", "", f"Made by: `{args.command}`", "",
        (f"{args.scenes} tuning scenes (dataset seed {args.dataset_seed}), rig `{args.rig.name}` at {args.size}x{args.size}, "
         f"SlotLifter rendered at {args.render_size}x{args.render_size}; columns as in `perception_quality.md`."), "",
        *quality_table(quality), "",
    ])
    print(report)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report)
    return 0


def parse_variant(variant: str) -> dict[str, float]:
    """"a=1,b=0.5" -> {"a": 1, "b": 0.5} (ints stay ints)."""
    fields = {}
    for item in filter(None, variant.split(",")):
        name, value = item.split("=")
        fields[name] = int(value) if value.lstrip("-").isdigit() else float(value)
    return fields


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=ROOT / "models" / "slotlifter-tabletop.pt")
    parser.add_argument("--rig", type=Path, default=ROOT / "calibration" / "rigs" / "sim-tabletop-4cam.yaml")
    parser.add_argument("--scenes", type=int, default=6)
    parser.add_argument("--dataset-seed", type=int, default=100)
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--render-size", type=int, default=64)
    parser.add_argument("--variants", nargs="*", default=DEFAULT_VARIANTS, help="SegmentConfig overrides, one row each")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "tune_segments.md")
    args = parser.parse_args(argv)
    args.command = " ".join(["python benchmarks/tune_segments.py", *(sys.argv[1:] if argv is None else argv)])
    return args


if __name__ == "__main__":
    sys.exit(main())
