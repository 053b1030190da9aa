"""Frame -> classified detections with an export folder: the deployed pipeline (no torch).

Extraction, preprocessing and the workspace scale come from the export's metadata, so a model sees
crops made exactly as in training; `extractor` and `workspace` may be overridden on purpose.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pickplace.detections import detection
from pickplace.runtime.bundle import Bundle
from pickplace.vision.extractors import make_extractor
from pickplace.vision.locate import WorkspaceSpec, frame_to_cm, locate
from pickplace.vision.preprocess import preprocess


def workspace_from(d: Mapping[str, Any]) -> WorkspaceSpec:
    return WorkspaceSpec(
        px_per_cm=float(d["px_per_cm"]),
        size_cm=None if d.get("size_cm") is None else tuple(float(v) for v in d["size_cm"]),
        corners_px=None
        if d.get("corners_px") is None
        else tuple(tuple(float(v) for v in c) for c in d["corners_px"]),
    )


class Predictor:
    """Finds, crops, preprocesses and classifies the objects of a frame."""

    def __init__(
        self,
        bundle: Bundle,
        extractor: Mapping[str, Any] | None = None,
        workspace: Mapping[str, Any] | None = None,
    ):
        self.bundle = bundle
        self.ws = workspace_from(workspace or bundle.meta["workspace"])
        self.extractor = make_extractor(extractor or bundle.meta["extractor"], self.ws.px_per_cm)
        self.method = bundle.meta["preprocess"]["method"]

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
        """Labels and scores of crops `gray[y:y+h, x:x+w]`."""
        p = self.bundle.probs(self.crops(gray, boxes))
        k = p.argmax(1) if len(p) else np.zeros(0, int)
        return [self.bundle.classes[i] for i in k], [float(p[j, i]) for j, i in enumerate(k)]

    def frame(self, bgr: np.ndarray) -> list[dict]:
        """The detections JSONL entries of one frame."""
        found = locate(bgr, self.extractor, self.ws)
        labels, scores = self.classify(bgr, [o.blob.bbox for o in found])
        return [
            detection(o.blob.bbox, o.center_px, o.center_cm, lab, s)
            for o, lab, s in zip(found, labels, scores, strict=True)
        ]

    def boxes(self, bgr: np.ndarray, boxes: list[tuple[int, int, int, int]]) -> list[dict]:
        """Classify given boxes (label boxes, `detector=labels`) instead of extracting."""
        labels, scores = self.classify(bgr, boxes)
        out = []
        for b, lab, s in zip(boxes, labels, scores, strict=True):
            c = (b[0] + b[2] / 2, b[1] + b[3] / 2)
            out.append(detection(b, c, frame_to_cm(self.ws, bgr.shape, c), lab, s))
        return out
