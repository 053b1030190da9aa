"""Grasp rules compared in the physics cell: grasps held per part kind.

    .venv/bin/python benchmarks/grasps.py [--scenes 32] [--jobs 2] [--out FILE]

The arm side alone: the ground-truth detections of the first `--scenes` synthetic scenes
(data/synthetic, `make data`; centres, body boxes and angles, as benchmarks/cell.py gives them),
one deploy each in the physics world with oriented grips, one row per rule:
  turn on the carry     arm.carry_yaw=home: the wrist turns back to home_yaw while carrying
  turn after the place  arm.carry_yaw=grip: it keeps the grip's yaw until the part is let go
  + round along         a candidate per-kind rule on top: a body the detector's box and angle
                        call round (length / width < 1.3: a ceramic disc, a standing can) is
                        gripped along its angle (for a disc, its leads' direction) instead of
                        across; applied by turning those detections' angles by 90 degrees
It prints, per rule, the share of the objects in the right bin and, per part kind, the grasps
held until let go over a bin out of the grips aimed at that kind (benchmarks/cell.py's count).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cell  # benchmarks/ is no package: its sibling's helpers

ROUND = 1.3  # the candidate rule's aspect under which a body is round
RULES = {
    "turn on the carry": (["arm.carry_yaw=home"], False),
    "turn after the place": (["arm.carry_yaw=grip"], False),
    "turn after the place + round along": (["arm.carry_yaw=grip"], True),
}


def body_aspect(bbox, angle_deg: float) -> float | None:
    """A body's length / width from its axis-aligned box (x, y, w, h) and its angle.

    A rectangle L x W at angle a has a box w = L|cos a| + W|sin a|, h = L|sin a| + W|cos a|;
    solved for L and W where the angle allows it (|cos 2a| >= 0.35: near 45 degrees every body's
    box is as wide as it is tall), else None, as when the box and the angle disagree.
    """
    c, s = abs(math.cos(math.radians(angle_deg))), abs(math.sin(math.radians(angle_deg)))
    det = c * c - s * s
    w, h = float(bbox[2]), float(bbox[3])
    if abs(det) < 0.35:
        return None
    length, width = (c * w - s * h) / det, (c * h - s * w) / det
    if length <= 0 or width <= 0:
        return None
    return max(length, width) / min(length, width)


def round_along(src: Path, dst: Path) -> int:
    """The detections of `src` with every round body's angle turned by 90 degrees; how many."""
    n = 0
    with open(dst, "w") as f:
        for line in open(src):
            r = json.loads(line)
            for d in r["detections"]:
                a = body_aspect(d["bbox"], d["angle_deg"])
                if a is not None and a < ROUND:
                    d["angle_deg"] = (d["angle_deg"] + 90.0) % 180.0
                    n += 1
            f.write(json.dumps(r) + "\n")
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=32)
    ap.add_argument("--jobs", type=int, default=2, help="deploys at once (one core each)")
    ap.add_argument("--out", type=Path, help="also write the table here (markdown)")
    a = ap.parse_args()
    if not (cell.DATA / "meta" / "scenes.json").is_file():
        raise SystemExit("benchmarks/grasps.py: no data/synthetic (`make data`)")
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        root = cell.scene_root(tmp, a.scenes)
        truth = cell.truth_jsonl(root, tmp / "truth.jsonl")
        turned = round_along(truth, tmp / "round_along.jsonl")
        todo = {name: (str(tmp / "round_along.jsonl" if along else truth),
                       ["arm.world=physics", "arm.orient=true", *extra])
                for name, (extra, along) in RULES.items()}
        with ThreadPoolExecutor(a.jobs) as ex:  # each deploy is its own process
            futs = {n: ex.submit(cell.run, n, src, x, tmp) for n, (src, x) in todo.items()}
            rows = {n: f.result() for n, f in futs.items()}
    kinds = sorted({k for r in rows.values() for k in r["kinds"]})
    md = [f"### Grasp rules: {a.scenes} synthetic scenes, ground-truth detections, physics, "
          f"oriented ({turned} detections called round by the candidate rule)", "",
          "| rule | in the right bin | " + " | ".join(kinds) + " |",
          "|---|---|" + "---|" * len(kinds)]
    for n, r in rows.items():
        s = r["summary"]
        cells = [f"{c['held']}/{c['gripped']} = {100 * c['held'] / c['gripped']:.0f} %"
                 if (c := r["kinds"].get(k)) and c["gripped"] else "-" for k in kinds]
        md.append(f"| {n} | **{s['sim_right']}/{s['sim_present']} = "
                  f"{100 * s['sim_right_share']:.1f} %** | " + " | ".join(cells) + " |")
    md += ["", f"command: .venv/bin/python benchmarks/grasps.py --scenes {a.scenes}"]
    cell.emit(md, a.out)


if __name__ == "__main__":
    main()
