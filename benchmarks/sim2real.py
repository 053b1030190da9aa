"""Sim-to-real transfer: classifiers trained on synthetic frames, tested on the real label boxes.

    .venv/bin/python benchmarks/sim2real.py [--models mlp,cnn] [--rows a,b,c,d] [--iters N]
        [--epochs N] [--threads N] [--out FILE.md]

Each row trains the paper's MLP (400-25-2, `model=mlp optim=gd`) and the small CNN
(`model=cnn optim=adam`) on one training set, composed from configs/train.yaml with Hydra's
Compose API (the product's defaults plus the overrides printed under the table):
  a  data=synthetic                        the synthetic workspace, look=paper
  b  data=tray                             the synthetic tray frames, look=tray
  c  data=partscounter data.holdout=0.2    the real frames, a fifth of the capture runs held out
  d  data=mix data.sets.real.holdout=0.2   tray + real, the same runs held out
Training crops are what `python -m pickplace.train` would cut for that config (label boxes, their
blobs and the negatives). One final model per row on all of them (pickplace.training.kfold
.fit_final: the train run's final model, the same weights and steps): no cross-validation, which
measures a model on more frames like its training frames; this measures it on other frames.

The test is always real: crops of the real label boxes of ../shared/data/partscounter
(`crops=labels`, no negatives, the row's preprocessing), the frames its config excludes left out.
Every label box is CAP or RES, so a box is called by the larger of the two outputs (no reject).
"all real": every label box (not for c and d, which train on most of them); "held-out runs":
those of the capture runs that c and d hold out (seed and share alike: checked identical). Per
class, as each frame boxes one class only and the held-out runs are mostly one class.

Found rate: the share of label boxes the robust extractor (the one that cuts the crops, at the
dataset's px_per_cm) finds, i.e. exactly one blob centre inside the box (the paper's FE rule,
pickplace.evaluation.match), on the tray scenes (CAP and RES boxes) and on every real frame
(the boxes of the class each frame labels: recall needs nothing more).

With ../shared/data/partscounter absent it says so in one line and exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from results import compose, pct  # noqa: E402

from pickplace.atomic import write_file  # noqa: E402
from pickplace.data.crops import CropSet, load  # noqa: E402
from pickplace.data.folds import capture_runs  # noqa: E402
from pickplace.data.sources import resolve_root  # noqa: E402
from pickplace.data.synth.generate import config_dict  # noqa: E402
from pickplace.data.synth.settings import look_config  # noqa: E402
from pickplace.data.yolo import pixel_box, read_data_yaml, read_labels, split_images  # noqa: E402
from pickplace.evaluation.match import FEScore, match_frame, score  # noqa: E402
from pickplace.schema import check  # noqa: E402
from pickplace.training.data import TrainData, crop_spec, load_train_data  # noqa: E402
from pickplace.training.kfold import device_of, dtype_of, fit_final  # noqa: E402
from pickplace.vision.extractors import make_extractor  # noqa: E402
from pickplace.vision.image import read_image  # noqa: E402

ROWS = {  # row -> (what it trains on, its data overrides)
    "a": ("synthetic (look=paper)", ["data=synthetic"]),
    "b": ("tray (look=tray)", ["data=tray"]),
    "c": ("real, other runs", ["data=partscounter", "data.holdout=0.2"]),
    "d": ("tray + real, other runs", ["data=mix", "data.sets.real.holdout=0.2"]),
}
REAL = ROWS["c"][1]  # the real set and its held-out runs, as rows c and d hold them out
TRAINS_ON_REAL = {"c", "d"}
# The paper's 2 x 20000 GD steps: 4x the MLP's time, ~70 s on tray's ~7300 crops on 2 free cores
# but up to ~16 min when other jobs share them. 10000 steps (one pass), as `make table1` uses on
# partscounter; `--iters 40000` is the paper's schedule (the passes are consecutive GD steps).
DEFAULT_ITERS = 10000
DEFAULT_EPOCHS = 30


def model_overrides(model: str, iters: int, epochs: int) -> list[str]:
    if model == "mlp":
        return ["model=mlp", "optim=gd", f"optim.iters={iters}", "optim.passes=1"]
    return ["model=cnn", "optim=adam", f"optim.epochs={epochs}"]


def compose_train(overrides: list[str]) -> DictConfig:
    """configs/train.yaml with `overrides`, checked as `python -m pickplace.train` checks it."""
    cfg = compose("train", overrides)
    check("train", cfg)
    return cfg


@dataclass
class RealTest:
    """The real label-box crops and which of them lie on the held-out runs."""

    crops: CropSet
    held: np.ndarray  # (n,) bool: the crop's frame is in a held-out capture run
    held_runs: int  # capture runs they make up
    excluded: int  # frames the real set's config leaves out


def real_test(cfg: DictConfig, d: DictConfig, real: TrainData) -> RealTest:
    """The label boxes of the real set `d`, cut with `cfg`'s preprocessing; `real` is row c's
    training data (its holdout names the held-out frames)."""
    spec = replace(crop_spec(cfg, data=d), crops="labels", negatives=False)
    cs = load(spec, cfg.cache_dir, log=sys.stderr)
    stems = np.array([Path(f).stem for f in cs.files])
    keep = ~np.isin(stems[cs.image], list(d.exclude)) & (cs.y >= 0)
    cs = cs.subset(keep)
    held = np.isin(np.array(cs.files)[cs.image], real.holdout)
    runs = capture_runs(cs.files, float(d.run_gap_s))[cs.image[held]]
    return RealTest(cs, held, len(np.unique(runs)), int(np.isin(stems, list(d.exclude)).sum()))


def scores(model: torch.nn.Module, cfg: DictConfig, cs: CropSet, rows: np.ndarray) -> dict:
    """Per-class recall and accuracy of the larger output on the crops `rows`."""
    x = torch.from_numpy(cs.x[rows]).unsqueeze(1).to(device_of(cfg), dtype_of(cfg))
    with torch.no_grad():
        pred = model(x).argmax(1).cpu().numpy()
    y = cs.y[rows]
    out = {"n": int(len(y)), "acc": float(np.mean(pred == y)) if len(y) else float("nan")}
    for k, c in enumerate(cs.classes):
        out[c] = float(np.mean(pred[y == k] == k)) if np.any(y == k) else float("nan")
        out[f"n_{c}"] = int(np.sum(y == k))
    return out


def cell(s: dict | None, classes: list[str]) -> str:
    if s is None:
        return "— (trained on them)"
    return " / ".join(pct(s[c]) for c in classes) + f" / {pct(s['acc'])} ({s['n']})"


def boxes(test: RealTest, rows: np.ndarray) -> str:
    """'N boxes (CAP n, RES n) on F frames' for the test crops `rows`."""
    y = test.crops.y[rows]
    per = ", ".join(f"{c} {int(np.sum(y == k))}" for k, c in enumerate(test.crops.classes))
    return f"{len(y)} boxes ({per}) on {len(np.unique(test.crops.image[rows]))} frames"


def found_rate(cfg: DictConfig, d: DictConfig) -> tuple[FEScore, int]:
    """The robust extractor's FE score on a dataset's scene split, over its boxes of d.classes."""
    root = resolve_root(d.root, d.name)
    names = read_data_yaml(root)["names"]
    ex = make_extractor(cfg.extractor, float(d.px_per_cm))
    matches, dets = [], []
    files = split_images(root, str(d.scene_split))
    for path in files:
        bgr = read_image(path)
        h, w = bgr.shape[:2]
        boxes = [pixel_box(b.bbox, w, h) for b in read_labels(root, d.scene_split, path, w, h)
                 if names[b.cls] in d.classes]
        centres = np.array([b.center for b in ex(bgr)], np.float64).reshape(-1, 2)
        matches.append(match_frame(np.array(boxes, np.float64).reshape(-1, 4), centres))
        dets.append(len(centres))
    return score(matches, dets), len(files)


def git_state() -> str:
    """The commit the code and configs came from, and whether they differed from it."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                              capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "pickplace", "configs"],
                               cwd=ROOT, text=True, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "an unknown commit"
    n = len(dirty.splitlines())
    return f"commit {head}" + (f" (+ {n} uncommitted files in pickplace/, configs/)" if n else "")


def same_look(root: Path, look: str) -> bool:
    """Whether a synthetic dataset's meta records the settings configs/look/<look>.yaml gives
    now (a dataset made on first use is never remade when the look changes); True if unknown."""
    meta = root / "meta" / "train.json"
    if not meta.is_file():
        return True
    return json.loads(meta.read_text()).get("config") == config_dict(look_config(look))


def log(msg: str) -> None:
    print(f"sim2real: {msg}", file=sys.stderr, flush=True)


def publish(md: list[str], out: Path | None, say=log) -> None:
    """A benchmark's markdown lines: printed, and written (atomically) to `out` when given."""
    text = "\n".join(md) + "\n"
    print(text, end="")
    if out is not None:
        write_file(out, text.encode())
        say(f"wrote {out}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="mlp,cnn", help="comma list of mlp, cnn")
    ap.add_argument("--rows", default="a,b,c,d", help="comma list of a, b, c, d")
    ap.add_argument("--iters", type=int, default=DEFAULT_ITERS, help="MLP GD steps (one pass)")
    ap.add_argument("--epochs", type=int, default=DEFAULT_EPOCHS, help="CNN Adam epochs")
    ap.add_argument("--threads", type=int, default=2, help="torch threads")
    ap.add_argument("--out", type=Path, default=None, help="also write the table here (.md)")
    args = ap.parse_args(argv)
    models = [m for m in args.models.split(",") if m]
    rows = [r for r in args.rows.split(",") if r]
    for what, got, known in (("--models", models, ("mlp", "cnn")), ("--rows", rows, ROWS)):
        bad = [v for v in got if v not in known]
        if bad or not got:
            ap.error(f"{what}: {','.join(bad) or 'empty'}: choose from {','.join(known)}")
    command = shlex.join(["python", "benchmarks/sim2real.py",
                          *(sys.argv[1:] if argv is None else argv)])
    out = args.out.resolve() if args.out else None
    os.chdir(ROOT)  # the configs' relative roots and cache, as `make` runs the product

    # Every config composed before any work: one snapshot of configs/ for all rows, while others
    # may be editing it (the tray look is tuned as this runs).
    ref_cfg = compose_train(REAL)
    tray_cfg = compose_train(ROWS["b"][1])
    jobs = [(r, m, model_overrides(m, args.iters, args.epochs) + ROWS[r][1])
            for r in rows for m in models]
    cfgs = [compose_train(o) for _, _, o in jobs]
    state = git_state()
    try:
        resolve_root(ref_cfg.data.root, ref_cfg.data.name)
    except FileNotFoundError as e:
        print(f"sim2real: {e}; every row is tested on it, so nothing was measured")
        return 0
    torch.set_num_threads(args.threads)
    t_all = time.perf_counter()
    tray_yaml = ROOT / "data" / "tray" / "data.yaml"  # the tray look may be retuned meanwhile
    tray_stamp = None

    log("the real set's crops and held-out runs (row c's training data)")
    real = load_train_data(ref_cfg)
    tests: dict[tuple, RealTest] = {}
    results, lines = [], []
    for (r, m, overrides), cfg in zip(jobs, cfgs, strict=True):
        log(f"{r}/{m}: {' '.join(overrides)}: loading crops")
        data = load_train_data(cfg)
        if tray_stamp is None and tray_yaml.is_file():
            tray_stamp = tray_yaml.stat().st_mtime_ns
        # Rows c and d must hold out the very runs the other rows are scored on.
        if r in TRAINS_ON_REAL:
            got = data.holdout if r == "c" else data.sets["real"].holdout
            assert got == real.holdout, f"row {r} holds out other real frames than row c"
        key = (str(cfg.preprocess.method), int(cfg.preprocess.size))
        if key not in tests:
            tests[key] = real_test(cfg, ref_cfg.data, real)
        test = tests[key]
        log(f"{r}/{m}: training on {len(data.y)} crops")
        fin = fit_final(cfg, data)
        loss = fin.history[-1]["loss"]
        log(f"{r}/{m}: trained in {fin.seconds:.1f} s (final loss {loss:.4f})")
        every = np.ones(len(test.crops.y), bool)
        results.append({
            "model": m, "row": r, "crops": len(data.y), "neg": int((data.y < 0).sum()),
            "seconds": fin.seconds,
            "all": None if r in TRAINS_ON_REAL else scores(fin.model, cfg, test.crops, every),
            "held": scores(fin.model, cfg, test.crops, test.held),
        })
        lines.append(f"- {r}/{m}: `{' '.join(overrides)}`")

    classes = list(real.classes)
    test = next(iter(tests.values()))
    cls = " / ".join(classes)
    md = [f"| model | trained on | train crops (negatives) | train s | all real: {cls} / acc % (n) "
          f"| held-out runs: {cls} / acc % (n) |", "|---|---|---:|---:|---|---|"]
    for res in results:
        md.append(f"| {res['model']} | {res['row']}: {ROWS[res['row']][0]} | {res['crops']} "
                  f"({res['neg']}) | {res['seconds']:.1f} | {cell(res['all'], classes)} | "
                  f"{cell(res['held'], classes)} |")
    on_real = sorted(TRAINS_ON_REAL & set(rows))
    rows_word = "rows" if len(on_real) > 1 else "row"
    checked = (f"; {rows_word} {' and '.join(on_real)} held out exactly these, asserted"
               if on_real else "")
    md += ["", f"Test: the real label boxes of {ref_cfg.data.root} (`crops=labels`, no negatives; "
           f"the {test.excluded} frames of configs/data/partscounter.yaml `exclude` left out), "
           "called by the larger of the two outputs. "
           f"All real: {boxes(test, np.ones(len(test.crops.y), bool))}. "
           f"Held-out runs: {boxes(test, test.held)} in {test.held_runs} capture runs "
           f"(`data.holdout=0.2`, seed {ref_cfg.seed}{checked}).", "",
           "Overrides of configs/train.yaml per row:", *lines]

    log("found rates of the robust extractor")
    fr_tray, n_tray = found_rate(tray_cfg, tray_cfg.data)
    fr_real, n_real = found_rate(ref_cfg, ref_cfg.data)
    md += ["", "Robust extractor found rate (label boxes with exactly one blob centre inside, "
           "pickplace.evaluation.match):",
           f"- tray scenes ({tray_cfg.data.root}, split {tray_cfg.data.scene_split}, CAP and RES "
           f"boxes): {100 * fr_tray.recall:.1f} % ({fr_tray.found} / {fr_tray.objects} boxes, "
           f"{n_tray} frames)",
           f"- real frames ({ref_cfg.data.root}, all {n_real} frames, labelled boxes): "
           f"{100 * fr_real.recall:.1f} % ({fr_real.found} / {fr_real.objects} boxes)",
           f"- difference tray − real: {100 * (fr_tray.recall - fr_real.recall):+.1f} points"]
    total = time.perf_counter() - t_all
    md += ["", f"Command: `{command}` at {state} ({args.threads} torch threads, "
           f"{total:.0f} s in all; "
           f"MLP `optim.iters={args.iters} optim.passes=1`, CNN `optim.epochs={args.epochs}`)"]
    now = tray_yaml.stat().st_mtime_ns if tray_yaml.is_file() else None
    if tray_stamp is not None and now != tray_stamp:
        md.append(f"Note: {tray_yaml.parent} was rewritten while this ran.")
    if not same_look(tray_yaml.parent, "tray"):
        md.append(f"Note: {tray_yaml.parent} was made with other look=tray settings than "
                  "configs/look/tray.yaml holds now (it is made only when missing).")
    publish(md, out, log)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
