"""The paper's Table 2 for any detections file: per scene FE accuracy, TP, TN, overall accuracy.

An object is FOUND when exactly one detection centre lies inside its body box (`match.py`). Of the
found objects, a capacitor whose one detection says CAP is a TP and a non-capacitor whose one
detection says its own class is a TN. Per scene: overall accuracy = (TP + TN) / found; over all
scenes the whole system = (TP + TN) / objects present (the paper's figures: pickplace/paper.py).

Real frames may be labelled for one class only (partscounter: `3_*` frames box every CAP and no
RES, `1_*` the reverse). There a frame scores only the classes it labels: a RES detection on a `3_*`
frame lands on an unboxed part or on nothing, and we cannot tell which, so it counts for nobody.

Scoring only; `load.py` reads a split into frames, `render.py` writes the table and the figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from pickplace.evaluation.match import match_frame
from pickplace.paper import TABLE2_TOTALS, TEXT
from pickplace.vision.geometry import centres_in_boxes


def ratio(num: float, den: float) -> float:
    """num / den, NaN when there is nothing to divide by (written as null in JSON)."""
    return num / den if den else float("nan")


@dataclass(frozen=True)
class Frame:
    """One image: its labelled objects (classes it labels only) and its detections."""

    image: str
    boxes: np.ndarray  # (n, 4) body boxes [x, y, w, h] in the detections' pixels
    labels: tuple[str, ...]  # (n,) class of each box
    labelled: tuple[str, ...]  # the classes this frame labels (all of them unless partial)
    detections: list[dict] | None  # None: the predictions file has no line for this image
    centers_cm: np.ndarray | None = None  # (n, 2) true centres from meta, when known


@dataclass
class ClassCount:
    """One class on the frames that label it."""

    objects: int = 0  # labelled objects of the class
    correct: int = 0  # of those, found and their one detection carries the class
    detections: int = 0  # detections carrying the class
    hits: int = 0  # of those, the one hit of an object of the class

    def add(self, other: ClassCount) -> None:
        for k in ("objects", "correct", "detections", "hits"):
            setattr(self, k, getattr(self, k) + getattr(other, k))


@dataclass
class SceneScore:
    """A row of Table 2 plus what the extra columns need."""

    image: str
    labelled: tuple[str, ...]
    predicted: bool
    capacitors: int
    non_capacitors: int
    found: int
    tp: int
    tn: int
    detections: int
    false_detections: int
    per_class: dict[str, ClassCount]
    errors_px: np.ndarray
    errors_cm: np.ndarray | None

    @property
    def objects(self) -> int:
        return self.capacitors + self.non_capacitors

    @property
    def fe_accuracy(self) -> float:
        return ratio(self.found, self.objects)

    @property
    def overall_accuracy(self) -> float:
        return ratio(self.tp + self.tn, self.found)

    def row(self) -> dict:
        """The scene as metrics.json writes it."""
        return {
            "image": self.image,
            "predicted": self.predicted,
            "labelled_classes": list(self.labelled),
            "capacitors": self.capacitors,
            "non_capacitors": self.non_capacitors,
            "objects": self.objects,
            "found": self.found,
            "fe_accuracy": self.fe_accuracy,
            "tp": self.tp,
            "tn": self.tn,
            "overall_accuracy": self.overall_accuracy,
            "detections": self.detections,
            "false_detections": self.false_detections,
            "center_error_px_median": median(self.errors_px),
            "center_error_cm_median": None if self.errors_cm is None else median(self.errors_cm),
        }


def median(values: np.ndarray | None) -> float:
    return float(np.median(values)) if values is not None and len(values) else float("nan")


def one_detection(boxes: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(n_boxes,) the index of the one detection centre inside each box, or -1 (not found)."""
    inside = centres_in_boxes(boxes, centres)
    hits = match_frame(boxes, centres).hits
    if inside.shape[1] == 0:
        return np.full(len(hits), -1, int)
    return np.where(hits == 1, inside.argmax(axis=1), -1)


def score_frame(frame: Frame, classes: Sequence[str]) -> SceneScore:
    """Table 2's row for one frame; `classes[0]` is the paper's capacitor, the rest are not."""
    dets = frame.detections or []
    centres = np.array([d["center_px"] for d in dets], np.float64).reshape(-1, 2)
    one = one_detection(frame.boxes, centres)
    said = [d.get("label") for d in dets]
    truth = np.array(frame.labels, dtype=object)
    right = np.array([j >= 0 and said[j] == t for j, t in zip(one, truth, strict=True)], bool)
    is_cap = truth == classes[0]
    owned = {int(j) for j in one if j >= 0}
    return SceneScore(
        image=frame.image,
        labelled=frame.labelled,
        predicted=frame.detections is not None,
        capacitors=int(is_cap.sum()),
        non_capacitors=int((~is_cap).sum()),
        found=int((one >= 0).sum()),
        tp=int((right & is_cap).sum()),
        tn=int((right & ~is_cap).sum()),
        detections=len(dets),
        false_detections=len(dets) - len(owned),
        per_class={c: count_class(c, truth, right, one, said) for c in frame.labelled},
        errors_px=centre_errors(box_centres(frame.boxes), dets, one, "center_px"),
        errors_cm=None
        if frame.centers_cm is None
        else centre_errors(frame.centers_cm, dets, one, "center_cm"),
    )


def count_class(c: str, truth: np.ndarray, right: np.ndarray, one: np.ndarray, said) -> ClassCount:
    """Precision and recall counts of class c on a frame that labels c."""
    # A detection is a hit of c when it is the one detection of some object of class c; counted
    # per detection (one detection can be the one hit of two overlapping boxes).
    hit_dets = {int(j) for j, t in zip(one, truth, strict=True) if j >= 0 and t == c}
    return ClassCount(
        objects=int((truth == c).sum()),
        correct=int((right & (truth == c)).sum()),
        detections=sum(s == c for s in said),
        hits=sum(said[j] == c for j in hit_dets),
    )


def box_centres(boxes: np.ndarray) -> np.ndarray:
    return boxes[:, :2] + boxes[:, 2:] / 2


def centre_errors(true: np.ndarray, dets: list[dict], one: np.ndarray, key: str) -> np.ndarray:
    """Distance from each found object's true centre to its one detection's `key` centre."""
    errs = [
        np.hypot(*(np.asarray(dets[j][key], float) - true[i])) for i, j in enumerate(one) if j >= 0
    ]
    return np.asarray(errs, np.float64)


@dataclass
class Evaluation:
    """Scores of a split plus what the loader had to say about the inputs."""

    scenes: list[SceneScore]
    classes: list[str]
    partial: str
    warnings: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)  # images with no predictions line
    unknown: list[str] = field(default_factory=list)  # predictions lines for no image of the split


def summarize(ev: Evaluation, extra: Mapping | None = None) -> dict:
    """metrics.json: totals, per class precision/recall, every scene, the paper's figures."""
    s = ev.scenes
    objects, found = sum(x.objects for x in s), sum(x.found for x in s)
    right = sum(x.tp + x.tn for x in s)
    has_cm = any(x.errors_cm is not None for x in s)
    cm = [x.errors_cm for x in s if x.errors_cm is not None]
    return {
        **(extra or {}),
        "classes": ev.classes,
        "partial": ev.partial,
        "images": len(s),
        "objects": objects,
        "found": found,
        "detections": sum(x.detections for x in s),
        "false_detections": sum(x.false_detections for x in s),
        "capacitors": sum(x.capacitors for x in s),
        "non_capacitors": sum(x.non_capacitors for x in s),
        "tp": sum(x.tp for x in s),
        "tn": sum(x.tn for x in s),
        "fe_accuracy": ratio(found, objects),
        "classifier_accuracy": ratio(right, found),
        "whole_system_accuracy": ratio(right, objects),
        "fe_accuracy_scene_mean": ratio(
            sum(x.fe_accuracy for x in s if x.objects), sum(1 for x in s if x.objects)
        ),
        "per_class": per_class(ev),
        "center_error_px_median": median(np.concatenate([x.errors_px for x in s] or [[]])),
        "center_error_cm_median": median(np.concatenate(cm)) if has_cm else None,
        "missing_images": ev.missing,
        "unknown_images": ev.unknown,
        "paper": {"table2": TABLE2_TOTALS, "text": TEXT},
        "scenes": [dict(scene=k, **x.row()) for k, x in enumerate(s, 1)],
    }


def per_class(ev: Evaluation) -> dict[str, dict]:
    out = {}
    for c in ev.classes:
        tot, frames = ClassCount(), 0
        for x in ev.scenes:
            if c in x.per_class:
                tot.add(x.per_class[c])
                frames += 1
        out[c] = {
            "precision": ratio(tot.hits, tot.detections),
            "recall": ratio(tot.correct, tot.objects),
            "objects": tot.objects,
            "detections": tot.detections,
            "correct": tot.correct,
            "frames": frames,
        }
    return out
