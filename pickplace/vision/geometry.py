"""Box geometry over arrays: which points fall inside which `[x, y, w, h]` boxes."""

from __future__ import annotations

import numpy as np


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
