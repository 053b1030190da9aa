"""From a camera frame to object boxes in frame pixels and centres in workspace centimetres.

Four ways to tie the frame to the workspace (configs/workspace/):
- `px_per_cm` only: the frame is the workspace at that scale (eq. 12: cm = px / px_per_cm);
- `size_cm` too: the paper's eq. 1-2 — the frame is first resized to the workspace's size in
  pixels, objects are found there, and boxes are mapped back to the frame as given;
- `corners_px` (TL, TR, BR, BL of the workspace in the frame): a homography maps frame pixels
  to cm, so a camera need not look straight down;
- `calibration` (a file from `python -m pickplace.calibrate`, read into a `Calibration`): the
  homography fitted to four ArUco markers; it also fixes the scale (`px_per_cm` becomes the
  frame's at its centre) and holds only for frames of the size it was fitted on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pickplace.paper import PX_PER_CM_96DPI
from pickplace.vision.calibration import Calibration
from pickplace.vision.extractors import Extractor
from pickplace.vision.geometry import blob_axis_deg
from pickplace.vision.types import Blob
from pickplace.vision.workspace import Workspace


@dataclass(frozen=True)
class Located:
    """One object: its blob in frame pixels, the eq. 10-11 centre, that centre in cm, and its
    long axis in frame pixels (`vision.geometry`: degrees in [0, 180), +x towards +y)."""

    blob: Blob
    center_px: tuple[float, float]
    center_cm: tuple[float, float]
    angle_deg: float


@dataclass(frozen=True)
class WorkspaceSpec:
    """How frame pixels relate to the workspace; see the module docstring."""

    px_per_cm: float = PX_PER_CM_96DPI
    size_cm: tuple[float, float] | None = None
    corners_px: tuple[tuple[float, float], ...] | None = None
    calibration: Calibration | None = None

    def __post_init__(self) -> None:
        if self.calibration is not None:
            cal = self.calibration
            if self.corners_px is not None:
                raise ValueError("workspace.calibration and workspace.corners_px are two ways to "
                                 "the same homography: give one")
            if self.size_cm is not None and tuple(map(float, self.size_cm)) != cal.size_cm:
                raise ValueError(f"workspace.size_cm={list(self.size_cm)} but the calibration "
                                 f"is of a {list(cal.size_cm)} cm workspace: leave size_cm null")
            # The markers measured the scale: size filters (extractor) and the learned
            # detector's resize must see the camera's, not the configured one.
            object.__setattr__(self, "px_per_cm", cal.px_per_cm)
        if not self.px_per_cm > 0:
            raise ValueError(f"workspace.px_per_cm={self.px_per_cm}: must be > 0")
        if self.corners_px is not None and self.size_cm is None:
            raise ValueError(
                "workspace.corners_px needs workspace.size_cm (the corners' span in cm)"
            )
        if self.size_cm is not None:
            Workspace(tuple(self.size_cm), self.px_per_cm)  # validates the size
        if self.corners_px is not None:
            Workspace.from_corners(self.corners_px, tuple(self.size_cm), self.px_per_cm)

    def to_dict(self) -> dict:
        return {
            "px_per_cm": self.px_per_cm,
            "size_cm": None if self.size_cm is None else list(self.size_cm),
            "corners_px": None if self.corners_px is None else [list(c) for c in self.corners_px],
            "calibration": None if self.calibration is None else self.calibration.path,
        }

    def homography_workspace(self, frame_shape: tuple[int, ...]) -> Workspace | None:
        """The Workspace whose homography maps this frame's pixels to cm (calibration or
        corners), or None for the scaled modes; a calibrated one checks the frame's size."""
        if self.calibration is not None:
            self.calibration.check_frame(frame_shape)
            return Workspace(self.calibration.size_cm, self.px_per_cm, self.calibration.px_to_cm)
        if self.corners_px is not None:
            return Workspace.from_corners(self.corners_px, tuple(self.size_cm), self.px_per_cm)
        return None


def _scaled(blob: Blob, sx: float, sy: float) -> Blob:
    x, y, w, h = blob.bbox
    x0, y0 = int(round(x * sx)), int(round(y * sy))
    x1, y1 = int(round((x + w) * sx)), int(round((y + h) * sy))
    return Blob((x0, y0, max(x1 - x0, 1), max(y1 - y0, 1)), blob.area, None)


def frame_to_cm(ws: WorkspaceSpec, frame_shape: tuple[int, ...], point) -> tuple[float, float]:
    """A point in pixels of the frame as given -> workspace cm, in each of the four modes."""
    w = ws.homography_workspace(frame_shape)
    if w is not None:
        return tuple(float(v) for v in w.px_to_cm(point))
    x, y = point
    if ws.size_cm is not None:  # eq. 1-2: the frame was resized to the workspace's pixels
        w = Workspace(tuple(ws.size_cm), ws.px_per_cm)
        fw, fh = w.size_px
        x, y = x * fw / frame_shape[1], y * fh / frame_shape[0]
    return (x / ws.px_per_cm, y / ws.px_per_cm)


def cm_to_frame(ws: WorkspaceSpec, frame_shape: tuple[int, ...], cm) -> tuple[float, float] | None:
    """Workspace cm -> a point in the frame's pixels (the inverse of `frame_to_cm`), or None
    in the resized mode (eq. 1-2), which has no live view to draw on."""
    w = ws.homography_workspace(frame_shape)
    if w is not None:
        from pickplace.vision.calibration import apply_homography

        return tuple(float(v) for v in apply_homography(np.linalg.inv(w.homography), [cm])[0])
    if ws.size_cm is not None:
        return None
    return (float(cm[0]) * ws.px_per_cm, float(cm[1]) * ws.px_per_cm)


def locate(bgr: np.ndarray, extractor: Extractor, ws: WorkspaceSpec) -> list[Located]:
    """Find the objects in a frame and say where they are, in frame pixels and workspace cm."""
    w = ws.homography_workspace(bgr.shape)
    if w is not None:
        blobs = extractor(bgr)
        return [Located(b, b.center, tuple(w.px_to_cm(b.center)), blob_axis_deg(b)) for b in blobs]
    if ws.size_cm is not None:
        w = Workspace(tuple(ws.size_cm), ws.px_per_cm)
        fitted = w.fit(bgr)
        sx, sy = bgr.shape[1] / fitted.shape[1], bgr.shape[0] / fitted.shape[0]
        out = []
        for b in extractor(fitted):  # the angle from the fitted mask mapped to frame pixels
            cx, cy = b.center
            out.append(Located(_scaled(b, sx, sy), (cx * sx, cy * sy), tuple(w.px_to_cm((cx, cy))),
                               blob_axis_deg(b, (sx, sy))))
        return out
    return [Located(b, b.center, frame_to_cm(ws, bgr.shape, b.center), blob_axis_deg(b))
            for b in extractor(bgr)]
