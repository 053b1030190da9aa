"""imdilate with strel('rectangle', [M N]) and imfill(BW, 'holes'), on OpenCV."""

from __future__ import annotations

import cv2
import numpy as np


def _as_u8(bw: np.ndarray, name: str) -> np.ndarray:
    bw = np.asarray(bw)
    if bw.ndim != 2:
        raise ValueError(f"{name}: want a 2-D binary image, got shape {bw.shape}")
    return (bw != 0).view(np.uint8) if bw.dtype != np.bool_ else bw.view(np.uint8)


def dilate_rect(bw: np.ndarray, size: tuple[int, int] = (3, 3)) -> np.ndarray:
    """imdilate(bw, strel('rectangle', [rows cols])) -> bool.

    MATLAB puts the origin of an n-long side at floor((n+1)/2) (1-based) and dilation reads
    the reflected element, so one pixel grows floor((n-1)/2) before and n-1-floor((n-1)/2)
    after, i.e. n//2 before for even n. OpenCV's default anchor n//2 reads exactly those
    pixels, so no anchor shift is needed, even sizes included. Outside the image counts as 0.
    """
    rows, cols = (int(v) for v in size)
    if rows < 1 or cols < 1:
        raise ValueError(f"dilate_rect: size must be positive, got {size}")
    src = _as_u8(bw, "dilate_rect")
    if rows == 1 and cols == 1:
        return src.astype(bool)
    se = cv2.getStructuringElement(cv2.MORPH_RECT, (cols, rows))  # OpenCV: (width, height)
    return cv2.dilate(src, se).view(bool)


def fill_holes(bw: np.ndarray) -> np.ndarray:
    """imfill(bw, 'holes') -> bool: background not 4-connected to the border becomes foreground.

    Same as `scipy.ndimage.binary_fill_holes` (default cross structure), done as one
    `cv2.floodFill` of the background from a 1-pixel frame added around the image.
    """
    src = _as_u8(bw, "fill_holes")
    h, w = src.shape
    canvas = np.zeros((h + 2, w + 2), np.uint8)
    canvas[1:-1, 1:-1] = src
    cv2.floodFill(canvas, None, (0, 0), 1, flags=4)  # the frame links every border pixel
    return (canvas[1:-1, 1:-1] == 0) | src.view(bool)
