"""The physical cell: synthetic scenes sorted in the pybullet world and the point one.

    .venv/bin/python benchmarks/cell.py [--weights checkpoints/demo] [--scenes 32] [--out FILE]

Runs `python -m pickplace.deploy arm=sim` over the default synthetic scenes (data/synthetic,
`make data`) in these settings, one deploy over the folder each:
  physics, oriented       arm.world=physics, the planner's yaw across each body (arm.orient=true)
  physics, fixed yaw      arm.world=physics arm.orient=false: every grip at the home yaw
  point world             arm.world=point (a grip within 6 mm takes the part, whatever its angle)
first with the export's detections and `passes=3` (after each job the sim camera draws the
table again, in the physics world from the parts' poses), then with the ground-truth detections
(meta's centres and body angles; one look, since a JSONL cannot look again): the arm side alone.
It prints the share of the objects in the right bin, what the grasps did per part kind (held to
a bin / aimed at it: a grip that closed on air counts against the part nearest the jaws), the
parts a neighbour's pick disturbed, and each scene's wall time (from the sim's scene file to its
last state file: every look's controller start, vision and physics steps) with the seconds
pybullet simulated. Last, benchmarks/calibrate.py's tilted-camera table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DATA, DEMO = ROOT / "data" / "synthetic", ROOT / "checkpoints" / "demo"
TARGET = 0.95
SETTINGS = {
    "physics, oriented": ["arm.world=physics", "arm.orient=true"],
    "physics, fixed yaw": ["arm.world=physics", "arm.orient=false"],
    "point world": ["arm.world=point"],
}


def scene_root(tmp: Path, n: int) -> Path:
    """A dataset root holding the first `n` scenes (links), so that meta still finds them."""
    root = tmp / "scenes_root"
    (root / "images" / "scenes").mkdir(parents=True)
    (root / "meta").mkdir()
    (root / "meta" / "scenes.json").symlink_to(DATA / "meta" / "scenes.json")
    for p in sorted((DATA / "images" / "scenes").glob("scene_*.jpg"))[:n]:
        (root / "images" / "scenes" / p.name).symlink_to(p)
    return root


def truth_jsonl(root: Path, path: Path, angles: bool = True) -> Path:
    """Ground-truth detections of the root's scenes as deploy reads them; with `angles`, each
    body's angle too, which the planner turns the wrist by (benchmarks/deploy.py: without)."""
    meta = json.loads((root / "meta" / "scenes.json").read_text())
    have = {p.name for p in (root / "images" / "scenes").glob("*.jpg")}
    with open(path, "w") as f:
        for im in meta["images"]:
            if im["file"] not in have:
                continue
            dets = [{"label": o["label"], "score": 1.0, "bbox": o["bbox"],
                     "center_px": o["center_px"], "center_cm": o["center_cm"],
                     **({"angle_deg": o["angle_deg"]} if angles else {})}
                    for o in im["objects"]]
            f.write(json.dumps({"image": str(root / "images" / "scenes" / im["file"]),
                                "width": im["width"], "height": im["height"],
                                "detections": dets}) + "\n")
    return path


def deploy(source: str, out: Path, extra: list[str]) -> dict:
    r = subprocess.run([sys.executable, "-m", "pickplace.deploy", f"source={source}",
                        f"out={out}", *extra], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "HYDRA_FULL_ERROR": "1"})  # a failure shows where
    if r.returncode:
        raise SystemExit(f"deploy {' '.join(extra)} failed: {r.stderr.strip()[-3000:]}")
    return json.loads((out / "summary.json").read_text())


def grasps(state: dict) -> list[tuple[str, bool]]:
    """(part kind, held until it was let go over a bin) for every grip aimed at a part: a
    grip that closed on air counts against the part nearest the jaws (`near`, physics)."""
    kind = {o["id"]: (o.get("shape") or {}).get("kind", o.get("label")) for o in state["objects"]}
    out, open_grip = [], None
    for e in state.get("events", []):
        if "grip" in e:
            if open_grip is not None:  # closed again without letting go: it was lost
                out.append((kind[open_grip], False))
            open_grip = e["grip"]
            if open_grip is None and e.get("near") in kind:
                out.append((kind[e["near"]], False))
        elif "drop" in e and e["drop"] == open_grip:
            out.append((kind[open_grip], str(e.get("where")).startswith("bin:")))
            open_grip = None
    if open_grip is not None:
        out.append((kind[open_grip], False))
    return out


def run(name: str, source: str, extra: list[str], tmp: Path) -> dict:
    out = tmp / name.replace(",", "").replace(" ", "_")
    t0 = time.perf_counter()
    s = deploy(source, out, extra)
    took = time.perf_counter() - t0
    walls, sims, kinds, disturbed, objects = [], [], defaultdict(Counter), 0, 0
    for st in sorted((out / "sim").glob("*.state.json")):
        sc = st.with_name(st.name.replace(".state", ".scene"))
        if sc.is_file():  # written when the scene's first session starts
            walls.append(st.stat().st_mtime - sc.stat().st_mtime)
        d = json.loads(st.read_text())
        sims.append((d.get("physics") or {}).get("sim_s", 0.0))
        for k, held in grasps(d):
            kinds[k]["gripped"] += 1
            kinds[k]["held"] += held
        objects += len(d["objects"])
        disturbed += sum(1 for o in d["objects"] if o.get("disturbed"))
    return {"summary": s, "wall": walls, "sim": sims, "kinds": kinds, "disturbed": disturbed,
            "objects": objects, "took": took}


def table(rows: dict[str, dict]) -> list[str]:
    lines = ["| world, grip | in the right bin | not right | detections left | grasps held "
             "| disturbed | wall per scene, median / max (all looks) | simulated per scene |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        s, k = r["summary"], r["kinds"]
        held, grip = sum(c["held"] for c in k.values()), sum(c["gripped"] for c in k.values())
        wrong = s["sim_present"] - s["sim_right"]
        sim = f"{np.median(r['sim']):.0f} s" if any(r["sim"]) else "-"
        lines.append(
            f"| {name} | **{s['sim_right']}/{s['sim_present']} = "
            f"{100 * s['sim_right_share']:.1f} %** | {wrong} | "
            f"{s['left_on_table']} | {held}/{grip} | {r['disturbed']}/{r['objects']} "
            f"| {np.median(r['wall']):.1f} / {max(r['wall']):.1f} s | {sim} |")
    return lines


def per_kind(rows: dict[str, dict]) -> list[str]:
    names = [n for n in rows if n.startswith("physics")]
    kinds = sorted({k for n in names for k in rows[n]["kinds"]})
    lines = ["| part kind | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for k in kinds:
        cells = []
        for n in names:
            c = rows[n]["kinds"].get(k, Counter())
            cells.append(f"{c['held']}/{c['gripped']} = {100 * c['held'] / c['gripped']:.0f} %"
                         if c["gripped"] else "-")
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=Path, default=DEMO)
    ap.add_argument("--scenes", type=int, default=32)
    ap.add_argument("--out", type=Path, help="also write the tables here (markdown)")
    a = ap.parse_args()
    if not (a.weights / "model.onnx").is_file():
        raise SystemExit(f"benchmarks/cell.py: no {a.weights}/model.onnx (`make demo`)")
    if not (DATA / "meta" / "scenes.json").is_file():
        raise SystemExit("benchmarks/cell.py: no data/synthetic (`make data`)")
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        root = scene_root(tmp, a.scenes)
        frames = str(root / "images" / "scenes")
        seen = {n: run(n, frames, [f"weights={a.weights}", "passes=3", *x], tmp)
                for n, x in SETTINGS.items()}
        gt = truth_jsonl(root, tmp / "truth.jsonl")
        truth = {f"{n}, ground truth": run(f"{n} gt", str(gt), x, tmp)
                 for n, x in SETTINGS.items()}
    cal = subprocess.run([sys.executable, "benchmarks/calibrate.py", "--tilt", "10"], cwd=ROOT,
                         capture_output=True, text=True).stdout.strip().splitlines()
    head = seen["physics, oriented"]["summary"]["sim_right_share"]
    fixed = seen["physics, fixed yaw"]["summary"]["sim_right_share"]
    gt_o, gt_f = (truth[f"physics, {k}, ground truth"]["summary"]["sim_right_share"]
                  for k in ("oriented", "fixed yaw"))
    md = [f"### The physical cell: {a.scenes} synthetic scenes, {a.weights.name} export, "
          "passes=3", "", *table(seen), "",
          f"Target: physics world, oriented, >= {100 * TARGET:.0f} % in the right bin after up "
          f"to three looks: {'met' if head >= TARGET else 'MISSED'} ({100 * head:.1f} %). "
          f"What orientation buys: {100 * (head - fixed):+.1f} points with this export's "
          f"detections, {100 * (gt_o - gt_f):+.1f} points with the true ones.", "",
          "### The arm side alone: ground-truth detections (centres and body angles), one look",
          "", *table(truth), "", "### Grasps per part kind (held until let go over a bin / "
          "gripped)", "", *per_kind({**seen, **truth}), "",
          "### Calibration by markers on a tilted camera (benchmarks/calibrate.py --tilt 10)",
          "", *[ln for ln in cal if ln.startswith("|") or ln.startswith("target")], "",
          f"command: .venv/bin/python benchmarks/cell.py --scenes {a.scenes}  (this machine, "
          f"{sum(r['took'] for r in {**seen, **truth}.values()):.0f} s of deploys)"]
    emit(md, a.out)


def emit(md: list[str], out: Path | None) -> None:
    """The markdown lines on stdout, and into `out` when given (benchmarks/grasps.py too)."""
    print("\n".join(md))
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("\n".join(md) + "\n")


if __name__ == "__main__":
    main()
