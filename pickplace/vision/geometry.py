"""Box geometry over arrays: which points fall inside which `[x, y, w, h]` boxes, and which way
a body's long axis points (the detections JSONL's `angle_deg`).

Angles are degrees in [0, 180), in image pixels from +x (right) towards +y (down), i.e. clockwise
on screen: the synthetic generator's meta `angle_deg` (`degrees(part.angle) % 180`).
"""

from __future__ import annotations

import cv2
import numpy as np

from pickplace.vision.types import Blob


def centres_in_boxes(boxes: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(n_boxes, n_dets) bool: detection centre inside box `[x, y, w, h]` (edges included)."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    c = np.asarray(centres, np.float64).reshape(-1, 2)
    x, y = c[None, :, 0], c[None, :, 1]
    return (
        (x >= b[:, None, 0])
        & (x <= b[:, None, 0] + b[:, None, 2])
        & (y >= b[:, None, 1])
        & (y <= b[:, None, 1] + b[:, None, 3])
    )


def box_axis_deg(w: float, h: float) -> float:
    """The long axis of an upright `w x h` box: 0 (along x) when w >= h, else 90."""
    return 0.0 if w >= h else 90.0


def long_axis_deg(mask: np.ndarray, scale: tuple[float, float] = (1.0, 1.0)) -> float:
    """The long axis of a bool mask's `cv2.minAreaRect`, degrees in [0, 180) (module docstring).

    `scale` (sx, sy) maps mask pixels to the pixels the angle is wanted in (a mask found in a
    resized frame): the rectangle is fitted to the mapped pixels, since a scale that differs in x
    and y changes angles (and can change which side is the long one). The direction comes from
    `cv2.boxPoints`' longer side, not from the rect's angle field, whose range and sign changed
    between OpenCV versions (4.5.1). A mask without pixels gives the box rule on its shape.
    """
    m = np.asarray(mask)
    sx, sy = float(scale[0]), float(scale[1])
    pts = cv2.findNonZero((m != 0).view(np.uint8))
    if pts is None:
        return box_axis_deg(m.shape[1] * sx, m.shape[0] * sy)
    hull = cv2.convexHull(pts).reshape(-1, 2).astype(np.float32)  # an affine map keeps hulls
    hull = (hull + 0.5) * np.float32((sx, sy))  # pixel centres, in the wanted pixels
    corners = cv2.boxPoints(cv2.minAreaRect(hull))
    a, b = corners[1] - corners[0], corners[2] - corners[1]
    dx, dy = a if np.hypot(*a) > np.hypot(*b) else b
    deg = float(np.degrees(np.arctan2(dy, dx))) % 180.0
    return 0.0 if deg >= 180.0 else deg  # -1e-9 % 180 rounds to 180.0


def blob_axis_deg(blob: Blob, scale: tuple[float, float] = (1.0, 1.0)) -> float:
    """A blob's long axis: from its mask, or the box rule on its (scaled) box without one."""
    if blob.mask is not None:
        return long_axis_deg(blob.mask, scale)
    _, _, w, h = blob.bbox
    return box_axis_deg(w * scale[0], h * scale[1])
