"""Whose workspace places the parts: one fixed scale (what deploy did before the cell owned its
workspace) against each scene's own meta (the default on the sim) and a calibration from the
frame's own markers (what a real cell does), on the sim arm, per export.

    .venv/bin/python benchmarks/workspace.py [--weights checkpoints/demo ...] [--scenes 8]
        [--out experiments/results/workspace.md]

Makes `--scenes` synthetic scenes of the paper look with markers (`markers=true`: the sheet on a
desk, tilted, with a border, so the frame is not the workspace) and the built-in synthetic
scene 0 (`data/synthetic`, made if missing: the frame is the workspace at 37.8 px/cm), then
sorts each with `python -m pickplace.deploy arm=sim passes=1`:
- the export's own scale for every frame (what deploy did before: 37.8 px/cm for an export
  trained on synthetic frames, 40 for one trained on the real photos);
- `workspace=default`: 37.8 px/cm for every frame (the synthetic camera's scale, given);
- no workspace given: each scene's own meta (its homography, for a framed frame);
- `workspace.calibration=`: `python -m pickplace.calibrate` on the frame itself (framed scenes).
Prints objects in the right bin, per class, and writes the markdown table.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable


def run(*args: str) -> subprocess.CompletedProcess:
    r = subprocess.run([PY, "-m", *args], cwd=REPO, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"workspace: {' '.join(args[:2])} failed: {r.stderr.strip()[-300:]}")
    return r


def sorted_right(out: Path, scenes: list[Path]) -> tuple[int, int, Counter, Counter]:
    """Right / present over the scenes' sim states, and per class."""
    s = json.loads((out / "summary.json").read_text())
    right, present = Counter(), Counter()
    for st in (out / "sim").glob("*.state.json"):
        for o in json.loads(st.read_text()).get("objects", []):
            if o.get("label") in (None, "OTHER"):
                continue
            present[o["label"]] += 1
            right[o["label"]] += o.get("where") == f"bin:{o['label']}"
    return s["sim_right"], s["sim_present"], right, present


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", nargs="+", default=[str(REPO / "checkpoints" / "demo")])
    ap.add_argument("--scenes", type=int, default=8)
    ap.add_argument("--out", default=str(REPO / "experiments" / "results" / "workspace.md"))
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    run("pickplace.data.synth", "markers=true", "n_train=2", "n_train_other=0",
        f"n_scenes={a.scenes}", f"n_scene_objects={12 * a.scenes}", f"out={tmp / 'framed'}")
    framed = sorted((tmp / "framed" / "images" / "scenes").glob("*.jpg"))
    from pickplace.data.sources import resolve_root

    plain = resolve_root("data/synthetic", "synthetic") / "images" / "scenes" / "scene_000.jpg"
    cals = []
    for f in framed:  # the camera calibrated on each frame's own markers
        c = tmp / "cal" / f"{f.stem}.json"
        run("pickplace.calibrate", f"source={f}", f"out={c}")
        cals.append(c)
    rows = []
    for w in a.weights:
        name = Path(w).name
        ppcm = json.loads((Path(w) / "pickplace.json").read_text())["workspace"]["px_per_cm"]
        export = f"the export's {ppcm:.1f} px/cm (before)"
        cases = [("built-in scene 0 (frame = workspace)", export, [plain], None),
                 ("built-in scene 0 (frame = workspace)", "workspace=default", [plain], None),
                 ("built-in scene 0 (frame = workspace)", "scene meta", [plain], None),
                 (f"{a.scenes} framed scenes (markers, tilted)", export, framed, None),
                 (f"{a.scenes} framed scenes (markers, tilted)", "scene meta", framed, None),
                 (f"{a.scenes} framed scenes (markers, tilted)", "calibration (markers)",
                  framed, cals)]
        for what, mode, files, cal in cases:
            tot = [0, 0, Counter(), Counter()]
            for i, f in enumerate(files):
                tag = "".join(ch if ch.isalnum() else "_" for ch in mode)  # a safe folder name
                out = tmp / "runs" / f"{name}-{tag}-{f.parent.parent.parent.name}-{i}"
                extra = ["workspace=default"] if mode == "workspace=default" else []
                if mode == export:  # what deploy did when the export's scale was the camera's
                    extra = ["workspace=default", f"workspace.px_per_cm={ppcm}"]
                if cal is not None:
                    extra = [f"workspace.calibration={cal[i]}"]
                run("pickplace.deploy", f"weights={w}", f"source={f}", "passes=1", f"out={out}",
                    *extra)
                got = sorted_right(out, [f])
                for k in range(4):
                    tot[k] += got[k]
            right, present, rc, pc = tot
            per = ", ".join(f"{c} {rc[c]}/{pc[c]}" for c in sorted(pc))
            rows.append(f"| {name} | {what} | {mode} | {right}/{present} "
                        f"({100 * right / max(present, 1):.1f} %) | {per} |")
            print(rows[-1], flush=True)
    ws = " ".join(str(Path(w).resolve().relative_to(REPO)) if Path(w).resolve().is_relative_to(REPO)
                  else w for w in a.weights)
    text = (f"*`.venv/bin/python benchmarks/workspace.py --weights {ws} --scenes {a.scenes}` "
            "(arm=sim, point world, passes=1):*\n\n"
        "| export | scenes | workspace | right bin | per class |\n|---|---|---|---|---|\n"
        + "\n".join(rows) + "\n")
    Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
