"""bwlabel + regionprops BoundingBox (paper section III.A.6) as `Blob`s."""

from __future__ import annotations

import cv2
import numpy as np

from pickplace.vision.types import Blob


def find_blobs(bw: np.ndarray, min_area: int = 1, order: str = "matlab") -> list[Blob]:
    """8-connected components of `bw` with at least `min_area` pixels.

    order="matlab" numbers them as bwlabel does: by where each one's first pixel comes in a
    column-major scan (leftmost column, then the top pixel in it); order="row" by the first
    pixel of a row-major scan (top row, then its leftmost pixel). OpenCV's own label numbers
    follow neither (its scan works on 2x2 blocks). Each Blob has the honest 0-based box and
    its own mask.
    """
    if order not in ("matlab", "row"):
        raise ValueError(f"find_blobs: unknown order {order!r} (want 'matlab' or 'row')")
    bw = np.asarray(bw)
    if bw.ndim != 2:
        raise ValueError(f"find_blobs: want a 2-D binary image, got shape {bw.shape}")
    src = bw.view(np.uint8) if bw.dtype == np.bool_ else (bw != 0).view(np.uint8)
    # BBDT computes the stats ~3x faster than the default (Spaghetti) here; labels are equal.
    n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(src, 8, cv2.CV_32S,
                                                                        cv2.CCL_BBDT)
    found = []
    for lab in np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= min_area) + 1:
        x, y, w, h, area = (int(v) for v in stats[lab])
        mask = labels[y:y + h, x:x + w] == lab
        if order == "matlab":  # the top pixel of the blob's leftmost column
            key = (x, y + int(np.argmax(mask[:, 0])))
        else:  # the leftmost pixel of its top row
            key = (y, x + int(np.argmax(mask[0, :])))
        found.append((key, Blob((x, y, w, h), area, mask)))
    found.sort(key=lambda kb: kb[0])
    return [b for _, b in found]


def matlab_bbox(blob: Blob) -> tuple[float, float, int, int]:
    """regionprops BoundingBox of the blob: [min_col - 0.5, min_row - 0.5, w, h], 1-based.

    That is (left + 0.5, top + 0.5, w, h) of the 0-based box. Note `imcrop(I, bbox)` on it
    returns (h+1) x (w+1) pixels; the numpy crop `I[top:top+h, left:left+w]` is the honest one.
    """
    x, y, w, h = blob.bbox
    return (x + 0.5, y + 0.5, w, h)
