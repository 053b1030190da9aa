"""Pictures of the `robust` extractor's stages: BGR uint8 images a person can look at."""

from __future__ import annotations

import cv2
import numpy as np

from pickplace.vision.types import Blob


def dim_outside(img: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """The frame with everything outside the workspace dimmed to a quarter."""
    out = img.copy()
    out[~inside] //= 4
    return out


def overlay(img: np.ndarray, mask: np.ndarray, strong: np.ndarray | None = None) -> np.ndarray:
    """The frame faded, `mask` painted magenta on top (and `strong` within it yellow)."""
    out = (img // 2 + 64).astype(np.uint8)
    out[mask] = (255, 0, 255)
    if strong is not None:
        out[strong & mask] = (0, 255, 255)
    return out


def draw_parts(img: np.ndarray, parts, dropped) -> np.ndarray:
    """Each candidate body (box, mask) in its own colour; the `dropped` ones boxed red."""
    out = (img // 2 + 64).astype(np.uint8)
    rng = np.random.default_rng(0)  # fixed colours: two runs give the same picture
    for (x, y, w, h), mask in parts:
        out[y:y + h, x:x + w][mask] = rng.integers(40, 256, 3).tolist()
    for x, y, w, h in dropped:
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (0, 0, 255), 1)
    return out


def draw_blobs(bgr: np.ndarray, blobs: list[Blob], colour=(0, 200, 0)) -> np.ndarray:
    """The frame with every blob's box and (eq. 10-11) centre drawn."""
    out = bgr.copy()
    for b in blobs:
        x, y, w, h = b.bbox
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), colour, 2)
        cx, cy = b.center
        cv2.circle(out, (int(cx), int(cy)), 2, (0, 0, 255), -1)
    return out
