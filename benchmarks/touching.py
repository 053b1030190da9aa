"""Why parts are not found on synthetic scenes: no detection centre in the body box, or two or more.

    .venv/bin/python benchmarks/touching.py --predictions experiments/detect/heatnet_tray.jsonl \
        [--root data/tray] [--split scenes] [--weights experiments/detect/heatnet_export]

"Found" is evaluate's rule (pickplace.evaluation.score.one_detection: exactly one detection centre
inside the body box). A part with none is a miss of the detector (merged into a neighbour's peak,
or never lit); a part with two holds a duplicate peak or, for touching parts, often the centre of
the neighbour whose axis-aligned box overlaps its own. Split by the generator's `touching` flag
(meta) and class, so the touching parts' misses can be told apart. The last column is the nearest
rule (pickplace.evaluation.match.nearest_one, evaluate's fe_accuracy_nearest): each centre counts
only for the overlapping box whose centre is nearest, so a neighbour's centre in an overlapping
axis-aligned box no longer makes "2+". Then the parts of neither class (the generator's transistors
and diodes, meta label OTHER) by what the detections inside their box say: with heatnet's OTHER
channel most should say OTHER (left on the table), not CAP or RES (a wrong bin).

With `--weights` (the heatnet export that made the predictions) each part the nearest rule does not
find is told by its heatmap: two or more centres count for it (a duplicate peak); its class's heat
reaches the threshold inside its box but no peak of its own does (merged: the 3x3 peak rule gave
it to a neighbour's peak, or a stronger cell beside it won); or its heat stays under the threshold
everywhere in its box (faint).
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from pickplace.data.yolo import read_data_yaml, split_images
from pickplace.detections import read_jsonl
from pickplace.evaluation.load import match_records, read_frame, read_meta
from pickplace.evaluation.match import nearest_one, nearest_owner


def frames(jsonl: Path, root: Path, split: str, classes: tuple[str, ...]):
    """Per frame of the split: its path, evaluate's frame, its meta, the meta objects of
    `classes` in read_frame's (the boxes') order and the detection centres (n, 2)."""
    names, meta = read_data_yaml(root)["names"], read_meta(root, split)
    images = split_images(root, split)
    got, _, _ = match_records(images, read_jsonl(jsonl))
    for p in images:
        frame, warn = read_frame(root, split, p, names, classes, got.get(p.name), meta[p.name])
        if warn:
            raise SystemExit(f"touching: {warn}")
        objs = [o for o in meta[p.name]["objects"] if o["label"] in classes]
        c = np.array([d["center_px"] for d in frame.detections or []], float).reshape(-1, 2)
        yield p, frame, meta[p.name], objs, c


def counts(jsonl: Path, root: Path, split: str, classes: tuple[str, ...]) -> Counter:
    """(touching|free, class, 0|1|2+) -> parts, and (touching|free, class, "nearest") -> parts
    found by the nearest rule, over every frame of the split."""
    out: Counter = Counter()
    for _, frame, m, objs, c in frames(jsonl, root, split, classes):
        near = nearest_one(frame.boxes, c)
        for o, (x, y, w, h), j in zip(objs, frame.boxes, near, strict=True):
            out[("touching" if o.get("touching") else "free", o["label"], "nearest")] += int(j >= 0)
            n = int(((c[:, 0] >= x) & (c[:, 0] < x + w) & (c[:, 1] >= y) & (c[:, 1] < y + h)).sum())
            out[("touching" if o.get("touching") else "free", o["label"], min(n, 2))] += 1
        for o in m["objects"]:
            if o["label"] not in classes:
                x, y, w, h = o["bbox"]
                said = sorted(d["label"] for d in frame.detections or [] if
                              x <= d["center_px"][0] <= x + w and y <= d["center_px"][1] <= y + h)
                out[("neither", o["kind"], "+".join(said) or "nothing")] += 1
    return out


def why_missed(weights: Path, jsonl: Path, root: Path, split: str, classes: tuple[str, ...]
               ) -> Counter:
    """(touching|free, class, duplicate|merged|faint) -> parts the nearest rule does not find."""
    import cv2

    from pickplace.runtime.bundle import load_bundle
    from pickplace.runtime.detector import DetectPredictor
    from pickplace.vision.heatmap import STRIDE

    pred = DetectPredictor(load_bundle(weights, 1))  # the export's own workspace, as predict's
    out: Counter = Counter()
    for p, frame, _, objs, c in frames(jsonl, root, split, classes):
        near, owner = nearest_one(frame.boxes, c), nearest_owner(frame.boxes, c)
        heat, _, (sx, sy) = pred.outputs(cv2.imread(str(p)))
        for i, (o, (x, y, w, h), j) in enumerate(zip(objs, frame.boxes, near, strict=True)):
            if j >= 0:
                continue
            k = pred.channels.index(o["label"])
            cells = heat[k, int(y * sy // STRIDE): int(np.ceil((y + h) * sy / STRIDE)) + 1,
                         int(x * sx // STRIDE): int(np.ceil((x + w) * sx / STRIDE)) + 1]
            why = ("duplicate" if (owner == i).sum() >= 2 else "merged"
                   if cells.size and cells.max() >= pred.thresholds[o["label"]] else "faint")
            out[("touching" if o.get("touching") else "free", o["label"], why)] += 1
    return out


def tables(jsonl: Path, root: Path, split: str, classes: tuple[str, ...],
           weights: Path | None = None) -> list[str]:
    """The markdown lines: found by centres per part kind and class, the parts of neither class,
    and with `weights` the nearest rule's misses told by their heatmap."""
    c = counts(jsonl, root, split, classes)
    md = ["| parts | class | n | found (1 centre) | no centre | 2+ centres | found, nearest "
          "rule |", "|---|---|---:|---:|---:|---:|---:|"]
    for kind in ("free", "touching"):
        for k in classes:
            v = [c[(kind, k, i)] for i in range(3)]
            md.append(f"| {kind} | {k} | {sum(v)} | {v[1]} | {v[0]} | {v[2]} | "
                      f"{c[(kind, k, 'nearest')]} |")
    md += ["", "| part of neither class | n | the detections in its box say |", "|---|---:|---|"]
    for kind in sorted({k[1] for k in c if k[0] == "neither"}):
        said = {k[2]: v for k, v in c.items() if k[:2] == ("neither", kind)}
        md.append(f"| {kind} | {sum(said.values())} | " + ", ".join(
            f"{s} {v}" for s, v in sorted(said.items(), key=lambda kv: -kv[1])) + " |")
    if weights is None:
        return md
    why = why_missed(weights, jsonl, root, split, classes)
    md += ["", "| parts the nearest rule does not find | class | duplicate | merged | faint |",
           "|---|---|---:|---:|---:|"]
    for kind in ("free", "touching"):
        for k in classes:
            md.append(f"| {kind} | {k} | " + " | ".join(
                str(why[(kind, k, w)]) for w in ("duplicate", "merged", "faint")) + " |")
    return md


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--predictions", type=Path, required=True, help="a predict JSONL")
    ap.add_argument("--root", type=Path, default=Path("data/tray"))
    ap.add_argument("--split", default="scenes")
    ap.add_argument("--classes", default="CAP,RES")
    ap.add_argument("--weights", type=Path, default=None,
                    help="the heatnet export that made the predictions: why each miss is one")
    a = ap.parse_args()
    print(f"{a.predictions} on {a.root} split {a.split}")
    print("\n".join(tables(a.predictions, a.root, a.split, tuple(a.classes.split(",")),
                           a.weights)))


if __name__ == "__main__":
    main()
