"""What a detections file got wrong, for a person to look at (evaluate's `montage=true`).

`misses.png`: every labelled object not found, per class, by how many detection centres its box
holds (none: the detector missed it; two or more: a duplicate peak, or a neighbour's centre in an
overlapping box). `false_picks.png`: every detection of a class that hits no object of that class
on a frame that labels it, by what it lies on (`score.false_picks`: shared, another class's box,
no box). Crops come from the frames themselves: on a dataset without a license (partscounter)
these files stay in the evaluation folder, outside the repo.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

from pickplace.atomic import write_file
from pickplace.data.gap import crop, montage
from pickplace.evaluation.score import Frame, false_picks, hit_classes, misses, one_detection
from pickplace.vision.image import read_image

MARGIN = 0.6  # of a box's long side around it: a crop shows its neighbours
COLS = 8


def _mark(c: np.ndarray, colour=(0, 0, 255)) -> np.ndarray:
    """A ring at the crop's centre: where the detection (or the missed box's centre) is."""
    h, w = c.shape[:2]
    cv2.circle(c, (w // 2, h // 2), 4, colour, 1, cv2.LINE_AA)
    return c


def blocks(frames: list[Frame], paths: list[Path], classes: list[str]):
    """(misses, false picks): {(class, why): [crop]} over every frame."""
    miss, false = defaultdict(list), defaultdict(list)
    for f, p in zip(frames, paths, strict=True):
        dets = f.detections or []
        centres = np.array([d["center_px"] for d in dets], np.float64).reshape(-1, 2)
        one = one_detection(f.boxes, centres)
        hits = hit_classes(one, np.array(f.labels, dtype=object), len(dets))
        said = [d.get("label") for d in dets]
        lost = misses(f.boxes, centres, one)
        wrong = {c: false_picks(f, centres, said, hits, c) for c in f.labelled if c in classes}
        if not lost and not any(wrong.values()):
            continue
        img = read_image(p)
        for i, why in lost:
            miss[(f.labels[i], why)].append(_mark(crop(img, f.boxes[i].astype(int), MARGIN)))
        for c, picks in wrong.items():
            for j, why in picks:
                _, _, w, h = dets[j]["bbox"]
                cx, cy = centres[j]
                s = max(w, h, 8)
                box = (int(round(cx - s / 2)), int(round(cy - s / 2)), s, s)
                false[(c, why)].append(_mark(crop(img, box, MARGIN)))
    return miss, false


def write_montages(out: Path, frames: list[Frame], paths: list[Path], classes: list[str],
                   per_block: int = 4 * COLS) -> dict[str, Path]:
    """misses.png and false_picks.png in `out` (atomic), at most `per_block` crops a block."""
    miss, false = blocks(frames, paths, classes)
    written = {}
    for name, got, title in (("misses", miss, "labelled objects not found (ring: box centre)"),
                             ("false_picks", false, "false picks by what they lie on (ring: "
                                                    "the detection centre)")):
        order = sorted(got, key=lambda k: (classes.index(k[0]) if k[0] in classes else 99, k[1]))
        # one montage a block, each as tall as its own crops need, stacked under one title
        parts = [montage([([f"{c}: {why}", f"{len(got[(c, why)])} in all"],
                           got[(c, why)][:per_block])], min(len(got[(c, why)]), per_block),
                         COLS, title=title if not k else "")
                 for k, (c, why) in enumerate(order)]
        img = np.vstack(parts) if parts else montage([(["nothing"], [])], 1, COLS, title=title)
        ok, buf = cv2.imencode(".png", img)
        written[name] = write_file(out / f"{name}.png", buf.tobytes())
    return written
