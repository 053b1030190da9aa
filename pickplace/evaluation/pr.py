"""Precision-recall curves of a detections file: per class, what each threshold would call it.

The classifier calls a detection c when c is its largest output and p_c >= a threshold t, so each
detection has one score at or above which it is called c, and none when c is not its largest
output (`called_score`). Per class c, on the frames that label c: precision(t) = called detections
that hit an object of c / called detections; recall(t) = objects of c whose one detection is called
at t / objects of c (score.py's module docstring defines "hit"). Without `probs` the label stands
for the argmax and `score` for p_c; an OTHER label without probs hides its argmax, so it is never
called. Pure: score.py gathers each frame's `ClassScores`, render.py draws them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

PR_THRESHOLDS = (0.5, 0.9, 0.99)  # evaluate's `pr_thresholds` default: the table's rows
CURVE_POINTS = 200  # enough to draw a curve; metrics.json stays readable with thousands of scores


@dataclass(frozen=True)
class ClassScores:
    """What one class's precision-recall curve needs from a frame that labels the class."""

    called: np.ndarray  # (k,) per detection that can be called c, the score it is called c from
    hit: np.ndarray  # (k,) bool: that detection hits an object of c
    objects: np.ndarray  # (n,) per object of c, its one detection's called score; NaN: never called
    with_probs: int = 0  # detections of the frame that carry every class's probs

    @staticmethod
    def pool(parts: Sequence[ClassScores]) -> ClassScores:
        """One set of scores over frames (their detections and objects side by side)."""

        def cat(key: str, dtype) -> np.ndarray:
            return np.concatenate([getattr(x, key) for x in parts] or [np.zeros(0, dtype)])

        return ClassScores(
            called=cat("called", float),
            hit=cat("hit", bool),
            objects=cat("objects", float),
            with_probs=sum(x.with_probs for x in parts),
        )


def called_score(d: dict, c: str) -> float | None:
    """The threshold up to which detection d is called c, None when c is not its largest output."""
    probs = d.get("probs")
    if probs:
        return float(probs[c]) if max(probs, key=probs.get) == c else None
    # No probs: the label stands for the argmax. An OTHER label hides it, so it is never called.
    if d.get("label") != c:
        return None
    # A label without a score was called without one: called at every threshold.
    return 1.0 if d.get("score") is None else float(d["score"])


def class_scores(
    c: str, dets: list[dict], hits: Sequence[set[str]], one: np.ndarray, truth: np.ndarray
) -> ClassScores:
    """Class c's precision-recall inputs on a frame that labels c."""
    at = [called_score(d, c) for d in dets]
    k = [j for j, v in enumerate(at) if v is not None]
    # Per object of c, the score its one detection is called c from; NaN: never (missed, merged).
    objs = [np.nan if j < 0 or at[j] is None else at[j] for j in one[truth == c]]
    return ClassScores(
        called=np.array([at[j] for j in k], np.float64),
        hit=np.array([c in hits[j] for j in k], bool),
        objects=np.array(objs, np.float64),
        with_probs=sum(bool(d.get("probs")) for d in dets),
    )


def at_least(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(len(t),) how many of `values` are >= each threshold (NaN counts as never)."""
    v = np.sort(values[~np.isnan(values)])
    return len(v) - np.searchsorted(v, t, side="left")


def pr_points(cs: ClassScores, thresholds: Sequence[float]) -> dict[str, list]:
    """Precision, recall and detections called at each threshold (NaN: nothing to divide by)."""
    t = np.asarray(thresholds, np.float64)
    called = at_least(cs.called, t)
    hits = at_least(cs.called[cs.hit], t)
    found = at_least(cs.objects, t)
    with np.errstate(invalid="ignore", divide="ignore"):
        precision = np.where(called > 0, hits / np.maximum(called, 1), np.nan)
        recall = found / len(cs.objects) if len(cs.objects) else np.full(len(t), np.nan)
    return {
        "thresholds": t.tolist(),
        "precision": np.round(precision, 6).tolist(),
        "recall": np.round(recall, 6).tolist(),
        "called": called.tolist(),
    }


def thin(n: int, most: int = CURVE_POINTS) -> np.ndarray:
    """At most `most` indices of n, evenly spread, the first and the last always kept."""
    if n <= most:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, most).round().astype(int))


def pr_class(parts: Sequence[ClassScores], op: Mapping, thresholds: Sequence[float]) -> dict:
    """One class's curve at every distinct score (thinned), its table at `thresholds` and the
    operating point (the file's own labels: `per_class`), from its scores on the frames that
    label it."""
    cs = ClassScores.pool(parts)
    scores = np.unique(cs.called)  # ascending: recall falls along the curve
    curve = pr_points(cs, scores[thin(len(scores))])
    table = pr_points(cs, thresholds)
    return {
        "frames": op["frames"],
        "objects": len(cs.objects),
        "scored_detections": len(cs.called),  # those that some threshold calls c
        "detections_with_probs": cs.with_probs,
        "distinct_scores": len(scores),
        "curve": curve,
        "table": [dict(zip(("threshold", "precision", "recall", "called"), row, strict=True))
                  for row in zip(*table.values(), strict=True)],
        "operating_point": {
            "precision": op["precision"],
            "recall": op["recall"],
            "called": op["detections"],
        },
    }
