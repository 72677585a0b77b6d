"""Session 59: the test run in two processes, one thread each (the whole split's run stopped once it had scenes 0-54, a
second on a copy of the data set's index that lists test scenes 55-99 only, the same scene folders). This writes their
scenes, in the split's order, as one report.json under OUT with the first run's header (its checkpoint, data, options);
`slotlifter eval ... --out OUT --resume` on the whole split then finds every scene scored and writes the summary with the
project's own code. python THIS A/report.json B/report.json OUT"""
import json
import sys
from pathlib import Path

from slotlifter_node.data.format import read_dataset_index

first, second = (json.loads(Path(p).read_text()) for p in sys.argv[1:3])
order = read_dataset_index(first["data"]).splits[first["split"]]
scored = {s["scene_id"]: s for s in first["scenes"]}
scored.update({s["scene_id"]: s for s in second["scenes"] if s["scene_id"] not in scored})
missing = [scene for scene in order if scene not in scored]
if missing:
    raise SystemExit(f"merge: {len(missing)} scenes of the split scored by neither run, the first {missing[0]}")
header = {key: value for key, value in first.items() if key not in ("scenes", "summary")}
out = Path(sys.argv[3])
out.mkdir(parents=True, exist_ok=True)
(out / "report.json").write_text(json.dumps({**header, "summary": None, "scenes": [scored[s] for s in order]}, indent=2))
print(f"wrote {out / 'report.json'}: {len(order)} scenes ({len(first['scenes'])} from the first run)")
