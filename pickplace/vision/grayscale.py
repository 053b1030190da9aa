"""MATLAB rgb2gray (paper eq. 3) on OpenCV's BGR arrays."""

from __future__ import annotations

import numpy as np

# MATLAB rgb2gray takes the first row of inv([1 .956 .621; 1 -.272 -.647; 1 -1.106 1.703]) (the
# inverse of its NTSC YIQ matrix), not the rounded 0.2989/0.5870/0.1140 the paper prints.
MATLAB_WEIGHTS = (0.298936021293775, 0.587043074451121, 0.114020904255103)  # R, G, B
PAPER_WEIGHTS = (0.2989, 0.5870, 0.1140)


def rgb2gray(bgr: np.ndarray, weights: str = "matlab") -> np.ndarray:
    """HxWx3 BGR (any numeric dtype, uint8 expected) -> HxW uint8 luminance.

    Computed in float64 and rounded half up, as MATLAB's uint8 cast does; `cv2.cvtColor` uses
    0.299/0.587/0.114 in fixed point and can differ by one level.
    """
    if weights == "matlab":
        wr, wg, wb = MATLAB_WEIGHTS
    elif weights == "paper":
        wr, wg, wb = PAPER_WEIGHTS
    else:
        raise ValueError(f"rgb2gray: unknown weights {weights!r} (want 'matlab' or 'paper')")
    bgr = np.asarray(bgr)
    if bgr.ndim == 2 and bgr.dtype == np.uint8:
        return bgr.copy()  # already gray: MATLAB would refuse, a pipeline is better served
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError(f"rgb2gray: want HxWx3 BGR, got shape {bgr.shape}")
    # MATLAB sums R, G, B in that order; keep it so float rounding matches.
    y = bgr[:, :, 2] * wr
    y += bgr[:, :, 1] * wg
    y += bgr[:, :, 0] * wb
    y += 0.5
    np.floor(y, out=y)
    np.clip(y, 0, 255, out=y)
    return y.astype(np.uint8)
