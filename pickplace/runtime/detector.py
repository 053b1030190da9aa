"""The learned detector deployed: frame -> heatnet outputs (onnxruntime) -> detections (no torch).

A frame is scaled so a cm spans the net's `px_per_cm` (from the workspace's scale), padded to a
multiple of 16, and decoded by `vision/heatmap.py`. Labels come from the heatmap's class, or, with
a classifier export beside it (`classifier=`), from that classifier on the detected boxes, with its
reject (`OTHER`): the open-set classifier's judgement on the learned detector's boxes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import cv2
import numpy as np

from pickplace.detections import OTHER, detection
from pickplace.vision.heatmap import box_of, decode
from pickplace.vision.locate import WorkspaceSpec, frame_to_cm

MULTIPLE = 16  # the net halves the frame four times


def net_input(rgb: np.ndarray) -> np.ndarray:
    """An RGB uint8 image at the net's scale -> (1, 3, H, W) float32 in [0, 1], padded (bottom
    and right) to a multiple of 16 with the grey that training puts off the frame; decoded
    centres are unaffected by the pad."""
    h, w = rgb.shape[:2]
    ph, pw = -h % MULTIPLE, -w % MULTIPLE
    x = np.full((h + ph, w + pw, 3), 128 / 255.0, np.float32)
    x[:h, :w] = rgb.astype(np.float32) / 255.0
    return np.ascontiguousarray(x.transpose(2, 0, 1)[None])


def scaled(bgr: np.ndarray, scale: float) -> np.ndarray:
    """The frame at the net's scale, as RGB: the one resize of training and deployment alike."""
    h, w = bgr.shape[:2]
    img = cv2.resize(bgr, (max(1, round(w * scale)), max(1, round(h * scale))),
                     interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def heat_channels(classes: list[str], other: bool) -> list[str]:
    """The net's heat channels by name: one per class, then OTHER when it has that channel."""
    return [*classes, OTHER] if other else list(classes)


def records(heat: np.ndarray, reg: np.ndarray, channels: list[str], thresholds: np.ndarray,
            scale: tuple[float, float], shape: tuple[int, ...], ws: WorkspaceSpec) -> list[dict]:
    """The detections JSONL entries of one frame's outputs (heat (K, h, w), reg (6, h, w)) for
    heat channels named `channels` (`heat_channels`); `scale` is (x, y) net pixels per frame
    pixel, `shape` the frame's. A peak of the OTHER channel is an OTHER detection (left on the
    table); `probs` holds the classes only, as every export's."""
    out = []
    sx, sy = scale
    for d in decode(heat, reg, thresholds, 1.0):
        c = (d["center"][0] / sx, d["center"][1] / sy)
        if not (0 <= c[0] < shape[1] and 0 <= c[1] < shape[0]):
            continue  # a peak in the pad: nothing of the frame is there
        size = (d["size"][0] / sx, d["size"][1] / sy)
        box = box_of(c, size, shape[1], shape[0])
        probs = {k: p for k, p in zip(channels, d["probs"].tolist(), strict=True) if k != OTHER}
        out.append(detection(box, c, frame_to_cm(ws, shape, c), channels[d["cls"]], d["score"],
                             probs, angle_deg=d["angle_deg"]))
    return out


def frame_px_per_cm(ws: WorkspaceSpec, shape: tuple[int, ...]) -> float:
    """Frame pixels per cm: a marker calibration's at the frame centre; with 4 corners, their
    mean side over the workspace's cm; for a frame fitted to a workspace size (eq. 1-2), the
    geometric mean of its two axes' scales; else the workspace's px_per_cm."""
    if ws.calibration is not None:
        return ws.calibration.px_per_cm
    if ws.corners_px is not None:
        c = np.asarray(ws.corners_px, np.float64)
        side = np.hypot(*(c - np.roll(c, -1, axis=0)).T)  # 0-1, 1-2, 2-3, 3-0
        wc, hc = (float(v) for v in ws.size_cm)
        return float(((side[0] + side[2]) / (2 * wc) + (side[1] + side[3]) / (2 * hc)) / 2)
    if ws.size_cm is not None:
        return float(np.sqrt(shape[1] / float(ws.size_cm[0]) * shape[0] / float(ws.size_cm[1])))
    return ws.px_per_cm


class DetectPredictor:
    """Finds and labels the parts of a frame with a heatnet export (and optionally a classifier)."""

    def __init__(self, bundle, workspace: Mapping[str, Any] | None = None,
                 thresholds: Mapping[str, float] | None = None, classifier=None):
        from pickplace.runtime.predictor import workspace_from

        self.bundle = bundle
        self.classes = list(bundle.meta["classes"])
        self.channels = list(bundle.meta.get("channels", self.classes))  # + OTHER, if it has one
        self.ws = workspace_from(workspace or bundle.meta["workspace"])
        self.net_ppcm = float(bundle.meta["input"]["px_per_cm"])
        thr = dict(bundle.meta["thresholds"])
        thr.update(thresholds or {})
        self.thresholds = {c: float(thr[c]) for c in self.channels}
        self.classifier = classifier  # a Predictor of a classify export, or None

    def set_workspace(self, ws: WorkspaceSpec) -> None:
        """Frames from now on are of this workspace (the cell's camera): the net still sees
        them at its own scale (`net_ppcm`), their cm come from `ws`."""
        self.ws = ws
        if self.classifier is not None:
            self.classifier.set_workspace(ws)

    def outputs(self, bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
        s = self.net_ppcm / frame_px_per_cm(self.ws, bgr.shape)
        img = scaled(bgr, s)
        heat, reg = self.bundle.session.run(["heat", "reg"], {"frame": net_input(img)})
        return heat[0], reg[0], (img.shape[1] / bgr.shape[1], img.shape[0] / bgr.shape[0])

    def frame(self, bgr: np.ndarray) -> list[dict]:
        """The detections JSONL entries of one frame."""
        heat, reg, scale = self.outputs(bgr)
        thr = np.array([self.thresholds[c] for c in self.channels], np.float32)
        dets = records(heat, reg, self.channels, thr, scale, bgr.shape, self.ws)
        if self.classifier is None or not dets:
            return dets
        labels, scores, probs = self.classifier.classify(bgr, [tuple(d["bbox"]) for d in dets])
        for d, lab, s, p in zip(dets, labels, scores, probs, strict=True):
            d["label"], d["score"] = lab, round(float(s), 6)
            d["probs"] = {k: round(float(v), 6) for k, v in p.items()}
        return dets

    def warm(self) -> None:
        """A first inference allocates: run it (and the classifier's) before a live frame."""
        self.bundle.session.run(
            ["heat", "reg"], {"frame": net_input(np.full((64, 64, 3), 255, np.uint8))})
        if self.classifier is not None:
            self.classifier.warm()
