"""Frame -> classified detections with an export folder: the deployed pipeline (no torch).

Extraction, preprocessing and the workspace scale come from the export's metadata, so a model sees
crops made exactly as in training; `extractor` and `workspace` may be overridden on purpose.
So do the reject thresholds: a detection is class k only when p_k is its largest output and
p_k >= k's threshold, else `OTHER` (neither; its score is its largest output).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pickplace.detections import OTHER, detection
from pickplace.runtime.bundle import Bundle
from pickplace.vision.calibration import read_calibration
from pickplace.vision.extractors import make_extractor
from pickplace.vision.geometry import box_axis_deg
from pickplace.vision.locate import WorkspaceSpec, frame_to_cm, locate
from pickplace.vision.preprocess import preprocess


def workspace_from(d: Mapping[str, Any]) -> WorkspaceSpec:
    """The workspace settings (a config group or an export's) as a spec; a `calibration` file
    is read here, once, not per frame."""
    return WorkspaceSpec(
        px_per_cm=float(d["px_per_cm"]),
        size_cm=None if d.get("size_cm") is None else tuple(float(v) for v in d["size_cm"]),
        corners_px=None
        if d.get("corners_px") is None
        else tuple(tuple(float(v) for v in c) for c in d["corners_px"]),
        calibration=None if d.get("calibration") is None else read_calibration(d["calibration"]),
    )


def thresholds_from(meta: Mapping[str, Any], reject: Mapping[str, Any] | None):
    """Per-class thresholds: the export's, or `reject.threshold` for all classes; None (the
    paper's plain argmax) with `reject.enabled=false` or an export from before thresholds."""
    reject = reject or {}
    if not reject.get("enabled", True):
        return None
    if reject.get("threshold") is not None:
        return {c: float(reject["threshold"]) for c in meta["classes"]}
    thr = meta.get("thresholds")
    if thr is None:
        return None
    missing = [c for c in meta["classes"] if c not in thr]
    if missing:
        raise ValueError(f"pickplace.json: thresholds name no {missing[0]!r}")
    return {c: float(thr[c]) for c in meta["classes"]}


def label_outputs(prob: np.ndarray, classes: list[str], thresholds: Mapping[str, float] | None):
    """Labels and scores of outputs (n, K): the largest output's class, or OTHER below its
    class's threshold; the score is the largest output either way."""
    if len(prob) == 0:
        return [], []
    k = prob.argmax(1)
    score = prob[np.arange(len(k)), k]
    labels = [classes[i] for i in k]
    if thresholds is not None:
        labels = [c if s >= thresholds[c] else OTHER for c, s in zip(labels, score, strict=True)]
    return labels, [float(s) for s in score]


class Predictor:
    """Finds, crops, preprocesses and classifies the objects of a frame."""

    def __init__(
        self,
        bundle: Bundle,
        extractor: Mapping[str, Any] | None = None,
        workspace: Mapping[str, Any] | None = None,
        reject: Mapping[str, Any] | None = None,
    ):
        self.bundle = bundle
        self.ws = workspace_from(workspace or bundle.meta["workspace"])
        self.extractor_cfg = extractor or bundle.meta["extractor"]
        self.extractor = make_extractor(self.extractor_cfg, self.ws.px_per_cm)
        self.method = bundle.meta["preprocess"]["method"]
        self.thresholds = thresholds_from(bundle.meta, reject)

    def set_workspace(self, ws: WorkspaceSpec) -> None:
        """Frames from now on are of this workspace (the cell's camera, not the export's): its
        cm, and the extractor's sizes at its scale."""
        if ws.px_per_cm != self.ws.px_per_cm:
            self.extractor = make_extractor(self.extractor_cfg, ws.px_per_cm)
        self.ws = ws

    def crops(self, gray: np.ndarray, boxes: list[tuple[int, int, int, int]]) -> np.ndarray:
        """The model's inputs, (n, size, size) float32: crops `gray[y:y+h, x:x+w]` preprocessed."""
        crops = np.array(
            [
                preprocess(gray[y : y + h, x : x + w], self.method, self.bundle.size)
                for x, y, w, h in boxes
            ],
            np.float32,
        )
        return crops.reshape(-1, self.bundle.size, self.bundle.size)

    def classify(self, gray: np.ndarray, boxes: list[tuple[int, int, int, int]]):
        """Labels (a class or OTHER), scores and per-class outputs of crops `gray[y:y+h, x:x+w]`."""
        p = self.bundle.probs(self.crops(gray, boxes))
        labels, scores = label_outputs(p, self.bundle.classes, self.thresholds)
        probs = [dict(zip(self.bundle.classes, row.tolist(), strict=True)) for row in p]
        return labels, scores, probs

    def frame(self, bgr: np.ndarray) -> list[dict]:
        """The detections JSONL entries of one frame."""
        found = locate(bgr, self.extractor, self.ws)
        labels, scores, probs = self.classify(bgr, [o.blob.bbox for o in found])
        return [
            detection(o.blob.bbox, o.center_px, o.center_cm, lab, s, pr, angle_deg=o.angle_deg)
            for o, lab, s, pr in zip(found, labels, scores, probs, strict=True)
        ]

    def warm(self) -> None:
        """A first inference allocates: run it before a live frame."""
        cal = self.ws.calibration  # which takes frames of its own size only
        w, h = cal.image_size if cal is not None else (64, 64)
        self.frame(np.full((h, w, 3), 255, np.uint8))
        self.classify(np.ones((32, 32), np.float32), [(0, 0, 20, 20)])

    def boxes(self, bgr: np.ndarray, boxes: list[tuple[int, int, int, int]]) -> list[dict]:
        """Classify given boxes (label boxes, `detector=labels`) instead of extracting."""
        labels, scores, probs = self.classify(bgr, boxes)
        out = []
        for b, lab, s, pr in zip(boxes, labels, scores, probs, strict=True):
            c = (b[0] + b[2] / 2, b[1] + b[3] / 2)
            cm = frame_to_cm(self.ws, bgr.shape, c)
            out.append(detection(b, c, cm, lab, s, pr, angle_deg=box_axis_deg(b[2], b[3])))
        return out
