"""The paper's Table 2 for any detections file: per scene FE accuracy, TP, TN, overall accuracy.

An object is FOUND when exactly one detection centre lies inside its body box (`match.py`): that
detection HITS it. Beside it, `fe_accuracy_nearest` counts found objects by `match.nearest_one`
(each centre counts only for the overlapping box whose centre is nearest), which stops touching
parts' overlapping boxes unfinding each other; every other figure keeps the paper's rule.

Of the found objects, a capacitor whose one detection says CAP is a TP and a
non-capacitor whose one detection says its own class is a TN (one that says OTHER is neither: the
robot leaves it). Per scene: overall accuracy = (TP + TN) / found; over all scenes the whole
system = (TP + TN) / objects present (the paper's figures: pickplace/paper.py).

Real frames may be labelled for one class only (partscounter: `3_*` frames box every CAP and no
RES, `1_*` the reverse). There a frame scores only the classes it labels: a RES detection on a `3_*`
frame lands on an unboxed part or on nothing, and we cannot tell which, so it counts for nobody.

Precision-recall curves (`pr`, `pr.py`): per class on the frames that label it, what each
threshold would call that class; the operating point is the file's own labels (= `per_class`).

Sorting (`sorting`): what a robot that bins every pick by its label does, over every detection. A
pick is a detection labelled one of the scored classes; it is sorted right when it hits an object
of its own class, sorted wrong when it hits an object of another class or, on a frame that labels
its class exhaustively, hits none of that class (junk, a distractor, a second centre on one part:
all go in a wrong bin, as precision counts them), and unchecked when it hits no labelled object on
a frame that does not label its class (an unboxed part or junk: we cannot tell). A detection
labelled OTHER is left on the table, never a wrong bin: left_parts when it hits a labelled object
(a part the robot misses), left_junk otherwise. A detection with no label or an unscored one is
unclassified. objects_left = labelled objects not sorted right (missed, merged, left or mis-sorted).

Scoring only; `load.py` reads a split into frames, `render.py` writes the tables and the figures.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from pickplace.detections import OTHER
from pickplace.evaluation.match import match_frame, nearest_one
from pickplace.evaluation.pr import PR_THRESHOLDS, ClassScores, class_scores, pr_class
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
    # boxes of the classes the frame does not score (an audit's OTHER, a 3_* frame's resistors):
    # they score nothing, they only say what a false pick lies on
    unscored: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    unscored_labels: tuple[str, ...] = ()


def add_counts(into, other) -> None:
    """Add a count dataclass's fields into another of its kind (summing frames)."""
    for f in fields(into):
        setattr(into, f.name, getattr(into, f.name) + getattr(other, f.name))


@dataclass
class ClassCount:
    """One class on the frames that label it."""

    objects: int = 0  # labelled objects of the class
    correct: int = 0  # of those, found and their one detection carries the class
    detections: int = 0  # detections carrying the class
    hits: int = 0  # of those, the one hit of an object of the class
    false: Counter = field(default_factory=Counter)  # the others by what they lie on (false_picks)
    missed: Counter = field(default_factory=Counter)  # objects not found, by why (misses)

    def add(self, other: ClassCount) -> None:
        add_counts(self, other)


@dataclass
class Sorting:
    """What a robot binning each pick by its label does with a frame (the module docstring)."""

    sorted_right: int = 0
    sorted_wrong: int = 0
    unchecked: int = 0
    left_parts: int = 0
    left_junk: int = 0
    unclassified: int = 0
    objects: int = 0
    objects_left: int = 0

    def add(self, other: Sorting) -> None:
        add_counts(self, other)

    def as_dict(self) -> dict[str, int]:
        """The counts as metrics.json writes them, with the sums a reader checks them by."""
        picks = self.sorted_right + self.sorted_wrong + self.unchecked
        left = self.left_parts + self.left_junk
        return {
            "detections": picks + left + self.unclassified,
            "picks": picks,
            "sorted_right": self.sorted_right,
            "sorted_wrong": self.sorted_wrong,
            "unchecked": self.unchecked,
            "left": left,
            "left_parts": self.left_parts,
            "left_junk": self.left_junk,
            "unclassified": self.unclassified,
            "objects": self.objects,
            "objects_left": self.objects_left,
        }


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
    found_nearest: int  # found by match.nearest_one
    errors_px: np.ndarray
    errors_cm: np.ndarray | None
    pr: dict[str, ClassScores] = field(default_factory=dict)  # the classes the frame labels
    sorting: Sorting = field(default_factory=Sorting)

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
            "found_nearest": self.found_nearest,
            "tp": self.tp,
            "tn": self.tn,
            "overall_accuracy": self.overall_accuracy,
            "detections": self.detections,
            "false_detections": self.false_detections,
            "center_error_px_median": median(self.errors_px),
            "center_error_cm_median": None if self.errors_cm is None else median(self.errors_cm),
            "sorting": self.sorting.as_dict(),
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
    hits = hit_classes(one, truth, len(dets))
    lost = misses(frame.boxes, centres, one)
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
        false_detections=sum(not h for h in hits),
        per_class={c: count_class(c, truth, right, said, hits,
                                  Counter(r for _, r in false_picks(frame, centres, said, hits, c)),
                                  Counter(r for i, r in lost if truth[i] == c))
                   for c in frame.labelled},
        found_nearest=int((nearest_one(frame.boxes, centres) >= 0).sum()),
        errors_px=centre_errors(box_centres(frame.boxes), dets, one, "center_px"),
        errors_cm=None
        if frame.centers_cm is None
        else centre_errors(frame.centers_cm, dets, one, "center_cm"),
        pr={c: class_scores(c, dets, hits, one, truth) for c in frame.labelled},
        sorting=sort_frame(said, hits, frame.labelled, classes, right),
    )


def hit_classes(one: np.ndarray, truth: np.ndarray, n_dets: int) -> list[set[str]]:
    """Per detection, the classes of the objects it hits: none for a false detection, two where
    it is the one centre inside two overlapping boxes."""
    out: list[set[str]] = [set() for _ in range(n_dets)]
    for j, t in zip(one, truth, strict=True):
        if j >= 0:
            out[j].add(str(t))
    return out


def misses(boxes: np.ndarray, centres: np.ndarray, one: np.ndarray) -> list[tuple[int, str]]:
    """(index, why) of each box not found (`one` < 0): "no centre" (the detector missed it) or
    "k centres" (a duplicate peak, or a neighbour's centre in an overlapping box)."""
    n = match_frame(boxes, centres).hits
    return [(int(i), "no centre" if n[i] == 0 else f"{int(n[i])} centres")
            for i in np.nonzero(one < 0)[0]]


def false_picks(frame: Frame, centres: np.ndarray, said: Sequence, hits: Sequence[set[str]],
                c: str) -> list[tuple[int, str]]:
    """(index, what it lies on) of each detection saying c that hits no object of c: a box of c
    itself ("shared": it holds two or more centres, so by the paper's rule none of them finds
    it), a box of another class, scored or not (its name: OTHER is a transistor or diode an
    audit boxed), or "no box" (junk, or a part nobody boxed)."""
    out = []
    boxes = np.vstack([frame.boxes.reshape(-1, 4), frame.unscored.reshape(-1, 4)])
    labels = (*frame.labels, *frame.unscored_labels)
    inside = centres_in_boxes(boxes, centres)  # (boxes, detections)
    for j, (s, h) in enumerate(zip(said, hits, strict=True)):
        if s != c or c in h:
            continue
        on = [labels[i] for i in np.nonzero(inside[:, j])[0]] if inside.size else []
        out.append((j, "shared" if c in on else min(on) if on else "no box"))
    return out


def count_class(
    c: str, truth: np.ndarray, right: np.ndarray, said: Sequence, hits: Sequence[set[str]],
    false: Counter | None = None, missed: Counter | None = None,
) -> ClassCount:
    """Precision and recall counts of class c on a frame that labels c (`false`: its false
    picks by what they lie on, `false_picks`; `missed`: its objects not found by why, `misses`)."""
    # Precision is counted per detection, recall per object: one detection can hit two boxes.
    return ClassCount(
        objects=int((truth == c).sum()),
        correct=int((right & (truth == c)).sum()),
        detections=sum(s == c for s in said),
        hits=sum(s == c and c in h for s, h in zip(said, hits, strict=True)),
        false=false if false is not None else Counter(),
        missed=missed if missed is not None else Counter(),
    )


def sort_one(label: str | None, hits: set[str], labelled: Sequence[str],
             classes: Sequence[str]) -> str:
    """The Sorting count one detection adds to (the module docstring)."""
    if label == OTHER:  # checked first: OTHER is the reject label even if named a class
        return "left_parts" if hits else "left_junk"
    if label not in classes:
        return "unclassified"
    if label in hits:
        return "sorted_right"
    # On a frame that labels the pick's class, landing on none of that class is a wrong bin.
    if hits or label in labelled:
        return "sorted_wrong"
    return "unchecked"


def sort_frame(said: Sequence, hits: Sequence[set[str]], labelled: Sequence[str],
               classes: Sequence[str], right: np.ndarray) -> Sorting:
    """A frame's Sorting counts; `right`: per labelled object, whether it is sorted right."""
    n = Counter(sort_one(s, h, labelled, classes) for s, h in zip(said, hits, strict=True))
    return Sorting(**n, objects=len(right), objects_left=int((~right).sum()))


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
    frames: list[Frame] = field(default_factory=list)  # what was scored, for montage.py
    paths: list[Path] = field(default_factory=list)  # each frame's image file


def summarize(
    ev: Evaluation, extra: Mapping | None = None, pr_thresholds: Sequence[float] = PR_THRESHOLDS
) -> dict:
    """metrics.json: totals, per class precision/recall and curves, sorting counts, every scene,
    the paper's figures."""
    s = ev.scenes
    classes = per_class(ev)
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
        "found_nearest": sum(x.found_nearest for x in s),
        "fe_accuracy_nearest": ratio(sum(x.found_nearest for x in s), objects),
        "classifier_accuracy": ratio(right, found),
        "whole_system_accuracy": ratio(right, objects),
        "fe_accuracy_scene_mean": ratio(
            sum(x.fe_accuracy for x in s if x.objects), sum(1 for x in s if x.objects)
        ),
        "per_class": classes,
        "pr": {c: pr_class([x.pr[c] for x in ev.scenes if c in x.pr], classes[c], pr_thresholds)
               for c in ev.classes},
        "sorting": sorting(ev),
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
            "false_picks": dict(sorted(tot.false.items())),
            "misses": dict(sorted(tot.missed.items())),
        }
    return out


def sorting(ev: Evaluation) -> dict[str, int]:
    tot = Sorting()
    for x in ev.scenes:
        tot.add(x.sorting)
    return tot.as_dict()
