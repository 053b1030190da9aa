"""The paper's feature-extraction score: is each labelled object found exactly once?

An object counts as found when exactly one detection's centre lies inside its body box (the
paper's "FE accuracy" = objects found / objects present). A detection is correct when it is that one
detection for some object; so precision = objects found / detections.

That rule counts a neighbour's centre against a part whenever their boxes overlap: two tilted parts
side by side each hold the other's centre in their axis-aligned box, so even the true centres find
only 146 of the 196 touching parts of the synthetic tray scenes. `nearest_one` is the rule without
that flaw, reported beside it (evaluate's `fe_accuracy_nearest`): each centre counts for the one box
it lies in whose centre is nearest (in pixels: relative to the box's size a large box would take
a small neighbour's centre), and an object is found when exactly one centre counts for it; a second
centre on one part still unfinds it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pickplace.vision.geometry import centres_in_boxes


@dataclass(frozen=True)
class FrameMatch:
    """How one frame's detections fall on its labelled boxes."""

    hits: np.ndarray  # (n_boxes,) number of detection centres inside each box
    owner: np.ndarray  # (n_dets,) index of the box a detection is the one hit of, or -1
    center_err: np.ndarray  # (n_found,) px distance from the box centre to its one detection

    @property
    def found(self) -> int:
        return int(np.sum(self.hits == 1))


def match_frame(boxes, centres) -> FrameMatch:
    """Match one frame: labelled body boxes (n, 4) against detection centres (m, 2)."""
    inside = centres_in_boxes(boxes, centres)
    hits = inside.sum(axis=1)
    owner = np.full(inside.shape[1], -1, int)
    errs = []
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    c = np.asarray(centres, np.float64).reshape(-1, 2)
    for i in np.nonzero(hits == 1)[0]:
        j = int(np.nonzero(inside[i])[0][0])
        owner[j] = i
        errs.append(np.hypot(*(c[j] - (b[i, :2] + b[i, 2:] / 2))))
    return FrameMatch(hits=hits, owner=owner, center_err=np.asarray(errs, np.float64))


def nearest_owner(boxes, centres) -> np.ndarray:
    """(n_dets,) the box each detection centre counts for under the nearest rule, or -1: of the
    boxes containing it, the one whose centre is nearest."""
    inside = centres_in_boxes(boxes, centres)
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    c = np.asarray(centres, np.float64).reshape(-1, 2)
    if not inside.size:
        return np.full(len(c), -1, int)
    d = ((c[None] - (b[:, None, :2] + b[:, None, 2:] / 2)) ** 2).sum(-1)  # (n_boxes, n_dets)
    owner = np.where(inside, d, np.inf).argmin(axis=0)
    return np.where(inside.any(axis=0), owner, -1)


def nearest_one(boxes, centres) -> np.ndarray:
    """(n_boxes,) the index of the one detection centre that counts for each box, or -1: every
    centre counts for the box containing it whose centre is nearest (`nearest_owner`)."""
    owner = nearest_owner(boxes, centres)
    out = np.full(len(np.asarray(boxes).reshape(-1, 4)), -1, int)
    for i in range(len(out)):
        mine = np.nonzero(owner == i)[0]
        if len(mine) == 1:
            out[i] = int(mine[0])
    return out


@dataclass(frozen=True)
class FEScore:
    """Totals over frames."""

    objects: int
    detections: int
    found: int
    center_err: np.ndarray  # per found object, in the unit the caller measured in

    @property
    def recall(self) -> float:
        return self.found / self.objects if self.objects else float("nan")

    @property
    def precision(self) -> float:
        return self.found / self.detections if self.detections else float("nan")


def score(
    frames: list[FrameMatch], detections: list[int], scale: list[float] | None = None
) -> FEScore:
    """Sum frame matches; `scale` (per frame) turns centre errors from px into another unit."""
    errs = [f.center_err / (scale[k] if scale else 1.0) for k, f in enumerate(frames)]
    return FEScore(
        objects=sum(len(f.hits) for f in frames),
        detections=sum(detections),
        found=sum(f.found for f in frames),
        center_err=np.concatenate(errs) if errs else np.zeros(0),
    )
