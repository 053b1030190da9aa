"""The learned detector (heatnet) against the robust extractor + CNN, in one table.

    .venv/bin/python benchmarks/detect.py [--steps N] [--set KEY=VALUE ...] [--cnn-epochs N]
        [--folds K] [--core C] [--rows cnn,heatnet,both] [--workdir experiments/detect]
        [--out FILE.md]

Rows, each built with the product's own commands (`python -m ...`, printed under the tables):
  1  robust extractor + CNN    train data=mix data.sets.real.holdout=0.2 model=cnn optim=adam
                               (sim2real's row d, with CV so the export carries reject thresholds),
                               export, predict detector=pipeline (the extractor it was trained with)
  2  heatnet                   train task=detect, export, predict detector=learned
  3  heatnet + open-set CNN    predict weights=<heatnet export> classifier=<row 1's export>
Each row is tested on
  real   the held-out capture runs of ../shared/data/partscounter: heatnet's metrics.json
         held_out_names, asserted equal to the CNN run's holdout_real.txt (neither trained on them);
         evaluate with the partscounter partial labels (3_* frames box CAP only, 1_* RES only), so a
         class's precision counts the frames that label it
  tray   the synthetic tray scenes (data/tray split scenes): every part boxed, and the generator's
         meta gives each object's true centre in cm, the frame's calibration and a `touching` flag
Columns: found and whole system (evaluate's fe_accuracy, whole_system_accuracy), per-class
precision, median centre error in cm, predict's own median ms/frame (threads=1, pinned to one core
with taskset), training seconds (metrics.json; row 3 = row 1 + row 2), and on the tray scenes the
found rate of the touching parts (score.one_detection: exactly one detection centre in the box).

Real centre error: evaluate's center_error_px_median over the data's 40 px/cm (no cm truth there).
Tray centre error, two figures: each detection's pixel centre through its frame's own calibration
(meta cm_to_px, inverted) against the true centre: the detector's error; and evaluate's
center_error_cm_median, which uses the export's one workspace scale (40 px/cm, no corners) while
the tray frames draw 30-60 px/cm and a tilt: mostly that calibration's error, not the detector's.

Training runs land in fixed folders under --workdir; `pickplace.train` skips a run whose folder
already holds a finished run of the same config, so a rerun after a crash resumes (export, predict
and evaluate always rerun). The defaults are the full benchmark (heatnet's default schedule, ~10 min
on 2 free cores; the CNN's 5-fold CV + final model, ~30 min); `--steps 30 --cnn-epochs 2 --folds 2`
checks the plumbing in a few minutes. With ../shared/data/partscounter absent it says so and
exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from results import pct  # noqa: E402
from sim2real import compose_train, git_state, publish  # noqa: E402  (same snapshot, commit line, output)

from pickplace.atomic import write_file  # noqa: E402
from pickplace.data.folds import capture_runs  # noqa: E402
from pickplace.data.sources import resolve_root  # noqa: E402
from pickplace.data.yolo import read_data_yaml, split_images  # noqa: E402
from pickplace.detections import read_jsonl  # noqa: E402
from pickplace.evaluation.load import match_records, read_frame, read_meta  # noqa: E402
from pickplace.evaluation.match import nearest_one  # noqa: E402
from pickplace.evaluation.score import one_detection  # noqa: E402

ROWS = {"cnn": "1: robust extractor + CNN", "heatnet": "2: heatnet",
        "both": "3: heatnet + open-set CNN"}
TARGETS = {  # the targets heatnet was built to meet, shown beside the figures
    "real": {"found": "≥ 95", "whole": "≥ 92", "CAP": "≥ 90", "RES": "≥ 90", "ms": "≤ 20"},
    "tray": {"found": "≥ 97", "touch": "≥ 90", "cm": "≤ 0.1", "ms": "≤ 20"},
}
MS = re.compile(r"median ([0-9.]+) ms/frame")
SHOWN: list[str] = []  # every command run, as the .md lists them


def log(msg: str) -> None:
    print(f"detect bench: {msg}", file=sys.stderr, flush=True)


def run(args: list[str], pin: list[str] | None = None) -> str:
    """`python <args>` (under `pin`, e.g. taskset), its stdout echoed to stderr and returned."""
    shown = shlex.join([*(pin or []), "python", *args])
    SHOWN.append(shown)
    log(shown)
    p = subprocess.Popen([*(pin or []), sys.executable, *args], stdout=subprocess.PIPE, text=True)
    out = []
    for line in p.stdout:  # streamed: a training run takes minutes
        print(line, end="", file=sys.stderr, flush=True)
        out.append(line)
    if p.wait():
        raise SystemExit(f"detect bench: `{shown}` failed (exit {p.returncode})")
    return "".join(out)


def tray_extras(jsonl: Path | None, root: Path, split: str, classes: list[str]) -> dict:
    """Touching parts found (by the paper's rule and by the nearest rule), and centre errors
    through each frame's own calibration, on the boxes evaluate scores (load.read_frame) and its
    matching (score.one_detection). Without `jsonl`: the same for the true centres as
    detections, the rules' ceiling."""
    names = read_data_yaml(root)["names"]
    meta = read_meta(root, split)
    images = split_images(root, split)
    got = match_records(images, read_jsonl(jsonl))[0] if jsonl else {}
    touch_n = touch_found = touch_nearest = found = found_nearest = 0
    errs = []
    for p in images:
        m = meta[p.name]
        frame, warn = read_frame(root, split, p, names, tuple(classes), got.get(p.name), m)
        if warn:
            raise SystemExit(f"detect bench: {warn}")
        objs = [o for o in m["objects"] if o["label"] in classes]  # read_frame's boxes, in order
        assert [o["label"] for o in objs] == list(frame.labels), f"{p.name}: meta and labels differ"
        dets = (frame.detections or []) if jsonl else [{"center_px": o["center_px"]} for o in objs]
        centres = np.array([d["center_px"] for d in dets], np.float64).reshape(-1, 2)
        one, near = one_detection(frame.boxes, centres), nearest_one(frame.boxes, centres)
        touching = np.array([bool(o.get("touching")) for o in objs], bool)
        touch_n += int(touching.sum())
        touch_found += int((one[touching] >= 0).sum())
        touch_nearest += int((near[touching] >= 0).sum())
        found, found_nearest = found + int((one >= 0).sum()), found_nearest + int((near >= 0).sum())
        px_to_cm = np.linalg.inv(np.array(m["cm_to_px"], np.float64))
        for i, j in enumerate(one):
            if j >= 0:
                q = px_to_cm @ [*centres[j], 1.0]
                errs.append(float(np.hypot(*(q[:2] / q[2] - objs[i]["center_cm"]))))
    return {"touch_n": touch_n, "touch_found": touch_found, "touch_nearest": touch_nearest,
            "found_true": found, "found_nearest_true": found_nearest,
            "cm_calibrated": float(np.median(errs)) if errs else float("nan")}


def num(v: float | None, digits: int) -> str:
    return "—" if v is None or v != v else f"{v:.{digits}f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="another override for heatnet's training (repeatable), e.g. "
                         "model.other=true: the candidate beside the default")
    ap.add_argument("--steps", type=int, default=None, help="heatnet optim.steps (default: its "
                    "config's schedule)")
    ap.add_argument("--cnn-epochs", type=int, default=30, help="CNN Adam epochs (sim2real's)")
    ap.add_argument("--folds", type=int, default=5, help="CNN cross-validation folds")
    ap.add_argument("--core", type=int, default=0, help="the core predict is pinned to (taskset); "
                    "-1: not pinned")
    ap.add_argument("--workdir", type=Path, default=Path("experiments/detect"))
    ap.add_argument("--out", type=Path, default=None, help="also write the tables here (.md)")
    ap.add_argument("--train-labels", choices=("audited", "shipped"), default="audited",
                    help="the real frames' labels the trainings read: the audit "
                    "(data/audits/partscounter.audit.json, the default) or as shipped")
    ap.add_argument("--rows", default="cnn,heatnet,both", help="the rows to build (comma list "
                    "of cnn, heatnet, both; both needs cnn)")
    args = ap.parse_args(argv)
    rows = [r for r in ROWS if r in args.rows.split(",")]
    if "both" in rows and "cnn" not in rows:
        raise SystemExit("detect bench: --rows: both (heatnet + CNN) needs cnn")
    command = shlex.join(["python", "benchmarks/detect.py",
                          *(sys.argv[1:] if argv is None else argv)])
    out = args.out.resolve() if args.out else None
    os.chdir(ROOT)  # the configs' relative roots and cache, as `make` runs the product
    cfg = compose_train(["task=detect"])  # the roots and splits the runs will use
    real, tray = cfg.data.sets.real, cfg.data.sets.tray
    classes = list(cfg.data.classes)
    try:
        resolve_root(real.root, real.name)
    except FileNotFoundError as e:
        print(f"detect bench: {e}; the real held-out rows need it, so nothing was measured")
        return 0
    tray_root = resolve_root(tray.root, tray.name)
    state, load = git_state(), os.getloadavg()[0]
    pin = [] if args.core < 0 or not shutil.which("taskset") else ["taskset", "-c", str(args.core)]
    if args.core >= 0 and not pin:
        log("no taskset here: predict runs unpinned (threads=1 still)")
    t_all = time.perf_counter()
    w = args.workdir
    cnn, hn = w / "cnn", w / "heatnet"
    cnn_x, hn_x = w / "cnn_export", w / "heatnet_export"

    labels = ["data.sets.real.audit=null"] if args.train_labels == "shipped" else []
    audit = real.audit  # the audited labels the real frames are also scored on
    if "cnn" in rows:
        run(["-m", "pickplace.train", "data=mix", "data.sets.real.holdout=0.2", "model=cnn",
             "optim=adam", f"optim.epochs={args.cnn_epochs}", f"folds={args.folds}", *labels,
             f"hydra.run.dir={cnn}", "progress=false"])
        run(["-m", "pickplace.export", f"run={cnn}", f"out={cnn_x}"])
    steps = ([] if args.steps is None else [f"optim.steps={args.steps}"]) + list(args.set)
    run(["-m", "pickplace.train", "task=detect", *steps, *labels, f"hydra.run.dir={hn}",
         "progress=false"])
    run(["-m", "pickplace.export", f"run={hn}", f"out={hn_x}"])

    # Both rows must be tested on frames neither trained on: the same capture runs held out.
    hm = json.loads((hn / "metrics.json").read_text())
    held = sorted(n.removeprefix("real/") for n in hm["held_out_names"] if n.startswith("real/"))
    if "cnn" in rows:
        cnn_held = sorted((cnn / "holdout_real.txt").read_text().split())
        assert held == cnn_held, (f"heatnet holds out {len(held)} real frames, the CNN run "
                                  f"{len(cnn_held)}: not the same list")
    only = w / "heldout_real.txt"
    write_file(only, "".join(n + "\n" for n in held).encode())
    n_runs = len(np.unique(capture_runs(held, float(real.run_gap_s))))
    secs = {"heatnet": hm["train_seconds"]}
    if "cnn" in rows:
        secs["cnn"] = json.loads((cnn / "metrics.json").read_text())["train_seconds"]
        secs["both"] = secs["cnn"] + secs["heatnet"]

    weights = {"cnn": [f"weights={cnn_x}", "detector=pipeline"],
               "heatnet": [f"weights={hn_x}", "detector=learned"],
               "both": [f"weights={hn_x}", f"classifier={cnn_x}"]}
    tests = {"real": [f"source={real.root}", f"split={real.split}", f"only={only}"],
             "tray": [f"source={tray.root}", f"split={tray.scene_split}"]}
    partial = {"real": "partial=prefix", "tray": "partial=none"}
    res: dict[tuple[str, str], dict] = {}
    for row, wts in [(r, weights[r]) for r in rows]:
        for test, src in tests.items():
            jsonl = w / f"{row}_{test}.jsonl"
            said = run(["-m", "pickplace.predict", *wts, *src, "threads=1", f"out={jsonl}"], pin)
            ms = MS.search(said)
            ev = w / f"{row}_{test}_eval"
            run(["-m", "pickplace.evaluate", f"predictions={jsonl}", *src, partial[test],
                 f"out={ev}"])
            m = json.loads((ev / "metrics.json").read_text())
            m["ms"] = float(ms.group(1)) if ms else float("nan")
            if test == "real" and audit is not None:  # the same detections, audited truth
                run(["-m", "pickplace.evaluate", f"predictions={jsonl}", *src, partial[test],
                     f"audit={audit}", f"out={ev}_audited"])
                res[(row, "real_audited")] = {
                    **json.loads((Path(f"{ev}_audited") / "metrics.json").read_text()),
                    "ms": m["ms"]}
            if test == "tray":
                m.update(tray_extras(jsonl, tray_root, str(tray.scene_split), classes))
            res[(row, test)] = m

    ppcm = float(real.px_per_cm)
    t = TARGETS["real"]
    md = ["# Learned detector vs robust extractor + CNN", "",
          f"Measured at {state} on {os.cpu_count()} cores (`nproc`; load average {load:.1f} at "
          f"the start), {time.perf_counter() - t_all:.0f} s in all: `{command}`", "",
          f"## Real held-out capture runs ({real.root}), trained on the labels "
          f"{args.train_labels}", "",
          "| row | found % | whole system % | CAP precision % | RES precision % "
          "| median centre error cm | ms / frame | train s |",
          "|---|---:|---:|---:|---:|---:|---:|---:|",
          f"| target | {t['found']} | {t['whole']} | {t['CAP']} | {t['RES']} | — "
          f"| {t['ms']} | — |"]
    scorings = [("real", "labels as shipped")] + (
        [("real_audited", f"audited labels ({audit})")] if audit is not None else [])
    for test, said in scorings:
        for row in rows:
            m = res[(row, test)]
            px = m["center_error_px_median"]
            md.append(f"| {ROWS[row]}, scored on the {said} | {pct(m['fe_accuracy'])} | "
                      f"{pct(m['whole_system_accuracy'])} | "
                      f"{pct(m['per_class']['CAP']['precision'])} | "
                      f"{pct(m['per_class']['RES']['precision'])} | "
                      f"{num(None if px is None else px / ppcm, 3)} | {num(m['ms'], 1)} | "
                      f"{secs[row]:.0f} |")
    r0 = res[(rows[0], "real")]
    pc = r0["per_class"]
    md += ["", f"{r0['images']} frames in {n_runs} capture runs (`task.holdout: 0.2` = "
           "`data.sets.real.holdout=0.2`, seed "
           f"{cfg.seed}; heatnet's held_out_names and the CNN run's holdout_real.txt asserted "
           f"equal), {r0['objects']} labelled objects ({r0['capacitors']} CAP, "
           f"{r0['non_capacitors']} RES). Precision per class on the frames that label it "
           f"(3_* CAP: {pc['CAP']['frames']} frames, 1_* RES: {pc['RES']['frames']}). Centre "
           f"error: evaluate's center_error_px_median (label box centre) / {ppcm:g} px/cm."]

    t = TARGETS["tray"]
    md += ["", f"## Synthetic tray scenes ({tray.root}, split {tray.scene_split})", "",
           "| row | found % | found on touching parts % | found, nearest rule % | touching, "
           "nearest rule % | whole system % | CAP precision % | RES precision % | median centre "
           "error cm | (evaluate's, one 40 px/cm scale) | ms / frame | train s |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
           f"| target | {t['found']} | {t['touch']} | — | — | — | — | — | {t['cm']} "
           f"| — | {t['ms']} | — |"]
    ceil = tray_extras(None, tray_root, str(tray.scene_split), classes)
    n_tray = res[(rows[0], "tray")]["objects"]
    md.append(f"| the true centres as detections (the rules' ceiling) | "
              f"{pct(ceil['found_true'] / n_tray)} | {pct(ceil['touch_found'] / ceil['touch_n'])} "
              f"| {pct(ceil['found_nearest_true'] / n_tray)} | "
              f"{pct(ceil['touch_nearest'] / ceil['touch_n'])} | — | — | — | — | — | — | — |")
    for row in rows:
        name, m = ROWS[row], res[(row, "tray")]
        md.append(f"| {name} | {pct(m['fe_accuracy'])} | "
                  f"{pct(m['touch_found'] / m['touch_n'] if m['touch_n'] else None)} | "
                  f"{pct(m['fe_accuracy_nearest'])} | "
                  f"{pct(m['touch_nearest'] / m['touch_n'] if m['touch_n'] else None)} | "
                  f"{pct(m['whole_system_accuracy'])} | "
                  f"{pct(m['per_class']['CAP']['precision'])} | "
                  f"{pct(m['per_class']['RES']['precision'])} | {num(m['cm_calibrated'], 3)} | "
                  f"{num(m['center_error_cm_median'], 3)} | {num(m['ms'], 1)} | "
                  f"{secs[row]:.0f} |")
    r0 = res[(rows[0], "tray")]
    md += ["", f"{r0['images']} frames, {r0['objects']} CAP and RES objects ({r0['capacitors']} "
           f"CAP, {r0['non_capacitors']} RES; OTHER parts unscored, a detection on one is "
           f"false), {r0['touch_n']} of them touching another part (meta `touching`; found = "
           "exactly one detection centre in the body box, pickplace.evaluation.score"
           ".one_detection; the nearest rule, match.nearest_one, counts each centre only for the "
           "overlapping box whose centre is nearest, so touching parts' axis-aligned boxes stop "
           "unfinding each other: the ceiling row scores the true centres). Centre error: each "
           "found object's detection centre (pixels) through "
           "its frame's calibration (meta cm_to_px, inverted) against the true centre_cm; "
           "evaluate's figure maps pixels with the export's one workspace scale instead, while "
           "each tray frame draws its own scale (30-60 px/cm) and tilt.", "",
           "## Notes", "",
           f"- Trained on the real frames' labels {args.train_labels}"
           + (f" (data.sets.real.audit={audit})" if args.train_labels == "audited" else
              " (data.sets.real.audit=null)") + ".",
           f"- CNN: {args.folds}-fold CV + the final model, `optim.epochs={args.cnn_epochs}`; "
           "its export's reject thresholds come from the CV predictions (row 1, and row 3's "
           "OTHER).",
           "- heatnet: " + (f"`optim.steps={args.steps}`" if args.steps is not None
                            else f"the default schedule ({hm['steps']} steps)")
           + (f" with `{' '.join(args.set)}`" if args.set else "")
           + f", trained on {hm['device']}; its peak thresholds were chosen on the held-out "
           "runs (" + ", ".join(f"{c} {v:.2f}" for c, v in hm["thresholds"].items()) + "), "
           "so its real figures are not fully independent of them.",
           "- ms / frame: predict's own printed median (its timer: detection and labelling, "
           "image reading excluded), onnxruntime `threads=1`"
           + (f", the process pinned to core {args.core} (`taskset`)" if pin else ", unpinned")
           + "; frames are 1280x720. Train s: metrics.json train_seconds (row 3 = row 1 + row 2).",
           "", "## Commands", "", *(f"{k}. `{c}`" for k, c in enumerate(SHOWN, 1))]
    publish(md, out, log)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
