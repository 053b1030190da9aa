"""Faint parts: the found rate by how far a part stands out from its surround.

    .venv/bin/python benchmarks/faint.py NAME=PREDICTIONS.jsonl [NAME=...] \
        [--source ../shared/data/partscounter] [--split train] \
        [--only experiments/detect/heldout_real.txt] [--audit data/audits/partscounter.audit.json]

Each labelled part of the frames (evaluate's loader: the audit's boxes where a frame has one, the
partscounter prefixes' classes elsewhere, `--only` the held-out capture runs) gets its contrast,
the colour distance between its body and what lies around it (pickplace.data.gap.contrast: a beige
resistor on the white tray ~10, a black can ~60), and "found" is evaluate's rule (exactly one
detection centre in its box). One row per class and contrast band (faint < 15, 15-30, >= 30),
one column per predictions file, so that models trained on different looks compare on the same
parts. `python -m pickplace.data.gap` prints the same contrast over a whole set, real and synthetic.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from pickplace.data.audit import read_audit, resolve_audit
from pickplace.data.gap import contrast
from pickplace.data.sources import read_names
from pickplace.detections import read_jsonl
from pickplace.evaluation.load import evaluate_split
from pickplace.evaluation.score import one_detection
from pickplace.vision.image import read_image

ROOT = Path(__file__).resolve().parent.parent
BANDS = ((0.0, 15.0, "faint, < 15"), (15.0, 30.0, "15-30"), (30.0, float("inf"), ">= 30"))
CLASSES = ("CAP", "RES")


def band(c: float) -> str:
    return next(name for lo, hi, name in BANDS if lo <= c < hi)


def tally(jsonl: Path, a: argparse.Namespace, cache: dict) -> Counter:
    """(class, band, "parts" | "found") -> count over the frames the file scores."""
    only = read_names(a.only) if a.only else None
    audit = read_audit(resolve_audit(a.audit, "--audit")) if a.audit else None
    ev = evaluate_split(read_jsonl(jsonl), a.source, a.split, list(CLASSES), "prefix", None,
                        only, audit)
    out: Counter = Counter()
    for f, p in zip(ev.frames, ev.paths, strict=True):
        if f.detections is None:
            continue
        c = np.array([d["center_px"] for d in f.detections], float).reshape(-1, 2)
        one = one_detection(f.boxes, c)
        if p not in cache:  # the same parts in every file: each frame read and measured once
            img = read_image(p)
            cache[p] = [contrast(img, box) for box in f.boxes]
        for i, lab in enumerate(f.labels):
            b = band(cache[p][i])
            out[(lab, b, "parts")] += 1
            out[(lab, b, "found")] += int(one[i] >= 0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("predictions", nargs="+", metavar="NAME=FILE")
    ap.add_argument("--source", type=Path, default=ROOT.parent / "shared/data/partscounter")
    ap.add_argument("--split", default="train")
    ap.add_argument("--only", default=str(ROOT / "experiments/detect/heldout_real.txt"))
    ap.add_argument("--audit", default=str(ROOT / "data/audits/partscounter.audit.json"))
    a = ap.parse_args()
    runs = {}
    for item in a.predictions:
        name, sep, path = item.partition("=")
        if not sep or not Path(path).is_file():
            raise SystemExit(f"benchmarks/faint.py: {item}: give NAME=FILE.jsonl of a file")
        runs[name] = Path(path)
    cache: dict = {}
    got = {n: tally(p, a, cache) for n, p in runs.items()}
    print("| class, contrast | parts | " + " | ".join(runs) + " |")
    print("|---|---|" + "---|" * len(runs))
    for cls in CLASSES:
        for _, _, b in BANDS:
            n = {got[r][(cls, b, "parts")] for r in runs}
            if n == {0}:
                continue
            assert len(n) == 1, f"the files score different parts: {n}"
            k = n.pop()
            cells = [f"{got[r][(cls, b, 'found')]} = {100 * got[r][(cls, b, 'found')] / k:.1f} %"
                     for r in runs]
            print(f"| {cls}, {b} | {k} | " + " | ".join(cells) + " |")
    print("\ncommand: .venv/bin/python benchmarks/faint.py " + shlex.join(sys.argv[1:]))


if __name__ == "__main__":
    main()
