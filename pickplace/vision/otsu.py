"""MATLAB graythresh (Otsu) and im2bw for uint8 images."""

from __future__ import annotations

import cv2
import numpy as np


def between_class_variance(counts: np.ndarray) -> np.ndarray:
    """sigma_b^2 for every threshold bin, computed as MATLAB graythresh does (NaN where undefined).

    `counts` is the 256-bin histogram; entry k is the variance when bins 0..k form class one.
    """
    c = np.asarray(counts, dtype=np.float64)
    p = c / c.sum()
    omega = np.cumsum(p)
    mu = np.cumsum(p * np.arange(1, p.size + 1))  # MATLAB's 1-based bin numbers
    mu_t = mu[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (mu_t * omega - mu) ** 2 / (omega * (1.0 - omega))


def graythresh(gray: np.ndarray) -> float:
    """Otsu level in [0, 1], exactly MATLAB's graythresh on a uint8 image.

    Differences from `cv2.THRESH_OTSU` that matter: the locations of a tied maximum are averaged
    (OpenCV keeps the first), and an image with one grey value (all sigma_b^2 NaN) gives 0.0.
    """
    gray = np.asarray(gray)
    if gray.dtype != np.uint8:
        raise ValueError(f"graythresh: want a uint8 image, got {gray.dtype}")
    if gray.size == 0:
        return 0.0
    if gray.ndim == 2 and gray.size < 2**24:  # calcHist counts in float32: exact below 2^24
        counts = cv2.calcHist([np.ascontiguousarray(gray)], [0], None, [256], [0, 256]).ravel()
    else:
        counts = np.bincount(gray.ravel(), minlength=256)
    sigma = between_class_variance(counts)
    # MATLAB's max() skips NaN; an all-NaN or Inf maximum fails isfinite(maxval): level 0.
    maxval = np.max(np.where(np.isnan(sigma), -np.inf, sigma))
    if not np.isfinite(maxval):
        return 0.0
    idx0 = float(np.mean(np.flatnonzero(sigma == maxval)))  # 0-based == MATLAB's idx - 1
    return idx0 / 255.0


def im2bw(gray: np.ndarray, level: float) -> np.ndarray:
    """MATLAB im2bw for uint8: `I > 255*level` (a tie at a half level goes to class zero)."""
    gray = np.asarray(gray)
    if gray.dtype != np.uint8:
        raise ValueError(f"im2bw: want a uint8 image, got {gray.dtype}")
    if not 0.0 <= level <= 1.0:
        raise ValueError(f"im2bw: level {level} is outside [0, 1]")
    return gray > 255.0 * level
