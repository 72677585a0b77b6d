"""Merge the report.json files of one evaluation run in parts (each on a copy of the data set's index that lists some of
the split's scenes, the same scene folders) into one report of the whole split, so that `slotlifter eval ... --out OUT
--resume` on the whole split finds every scene scored and writes the summary with the project's own code.

    python tools/merge_reports.py --data data/tabletop-64 --out OUT PART/report.json [PART/report.json ...]

The header (checkpoint, options) is the first part's, with `data` set to --data; every part must share it otherwise,
and every scene of the split must be scored by some part. (First written as session 59's merge_reports.py record.)"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from slotlifter_node.data.format import read_dataset_index


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("parts", type=Path, nargs="+", help="report.json of each part")
    parser.add_argument("--data", type=Path, required=True, help="the whole data set, as the merged report's header names it")
    parser.add_argument("--out", type=Path, required=True, help="folder for the merged report.json")
    args = parser.parse_args()
    reports = [json.loads(path.read_text()) for path in args.parts]
    header = {key: value for key, value in reports[0].items() if key not in ("scenes", "summary", "data")}
    for path, report in zip(args.parts, reports):
        other = {key: value for key, value in report.items() if key not in ("scenes", "summary", "data")}
        if other != header:
            raise SystemExit(f"merge_reports: {path} was run with other options than {args.parts[0]}: {sorted(k for k in header if header[k] != other.get(k))}")
    order = read_dataset_index(args.data).splits[header["split"]]
    scored = {}
    for report in reports:
        scored.update({scene["scene_id"]: scene for scene in report["scenes"] if scene["scene_id"] not in scored})
    missing = [scene for scene in order if scene not in scored]
    if missing:
        raise SystemExit(f"merge_reports: {len(missing)} scenes of the {header['split']} split scored by no part, the first {missing[0]}")
    args.out.mkdir(parents=True, exist_ok=True)
    merged = {**header, "data": str(args.data), "summary": None, "scenes": [scored[scene] for scene in order]}
    (args.out / "report.json").write_text(json.dumps(merged, indent=2))
    print(f"wrote {args.out / 'report.json'}: {len(order)} scenes from {len(reports)} parts")


if __name__ == "__main__":
    main()
