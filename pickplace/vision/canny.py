"""Canny edges as MATLAB R2012b `edge(I, 'canny')` computes them, and a fast OpenCV twin.

`canny_matlab` follows edge.m step by step (smoothGradient, selectThresholds,
cannyFindLocalMaxima, bwselect); `canny_fast` keeps MATLAB's filters and threshold rule but hands
non-maximum suppression and hysteresis to `cv2.Canny`, whose suppression compares whole pixels
instead of interpolating, so a few edge pixels move. `edge_f1` measures how far they agree.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

PERCENT_NOT_EDGES = 0.7  # edge.m: PercentOfPixelsNotEdges
THRESHOLD_RATIO = 0.4  # edge.m: ThresholdRatio, low = 0.4 * high
_INT16_SCALE = 32000.0  # |gradient| max mapped here: room below 32767, and 2*32000^2 < 2^31


def matlab_kernels(sigma: float = math.sqrt(2)) -> tuple[np.ndarray, np.ndarray]:
    """edge.m smoothGradient's 1-D Gaussian and derivative-of-Gaussian, float64, conv order.

    Length 8*ceil(sigma) (16 for sqrt 2: even, so the taps sit at half-integers), the Gaussian
    normalised to sum 1, its numerical `gradient` split into halves normalised to +1 and -1.
    """
    if not sigma > 0:
        raise ValueError(f"canny: sigma must be > 0, got {sigma}")
    length = 8 * math.ceil(sigma)
    x = np.arange(length) - (length - 1) / 2.0
    gauss = np.exp(-(x**2) / (2 * sigma**2)) / (math.sqrt(2 * math.pi) * sigma)
    gauss /= gauss.sum()
    deriv = np.gradient(gauss)  # same one-sided ends and central interior as MATLAB gradient
    pos, neg = deriv > 0, deriv < 0
    deriv[pos] /= deriv[pos].sum()
    deriv[neg] /= abs(deriv[neg].sum())
    return gauss, deriv


def _as_unit_float(img: np.ndarray) -> np.ndarray:
    """edge.m: double stays double, everything else goes through im2single (uint8 -> /255)."""
    img = np.asarray(img)
    if img.ndim != 2 or img.size == 0:
        raise ValueError(f"canny: want a non-empty 2-D gray image, got shape {img.shape}")
    if img.dtype == np.float64:
        return img
    if img.dtype == np.uint8:
        return img.astype(np.float32) / np.float32(255)
    if img.dtype == np.uint16:
        return img.astype(np.float32) / np.float32(65535)
    if img.dtype == np.bool_:
        return img.astype(np.float32)
    if img.dtype == np.float32:
        return img
    raise ValueError(f"canny: unsupported dtype {img.dtype}")


def select_thresholds(mag: np.ndarray, thresh=None) -> tuple[float, float]:
    """edge.m selectThresholds on a magnitude normalised to [0, 1] -> (low, high).

    Automatic: imhist(mag, 64) puts x in bin floor(63x + 0.5); high is the first (1-based) bin
    whose cumulative count exceeds 0.7*rows*cols, divided by 64 (sic: 63 bin steps, / 64).
    """
    if thresh is None:
        return _auto_thresholds(_imhist64(mag), mag.size)
    t = np.atleast_1d(np.asarray(thresh, dtype=np.float64))
    if t.size == 1:
        if not 0 < t[0] < 1:
            raise ValueError(f"canny: threshold must be in (0, 1), got {t[0]}")
        return THRESHOLD_RATIO * float(t[0]), float(t[0])
    if t.size == 2 and 0 <= t[0] < t[1] < 1:
        return float(t[0]), float(t[1])
    raise ValueError(f"canny: thresh must be high or [low, high] with low < high < 1, got {thresh}")


def _imhist64(mag: np.ndarray) -> np.ndarray:
    """imhist(mag, 64) for float mag in [0, 1]: imhistc's bin is floor(63*x + 0.5), 63*x rounded
    in the input's own precision.

    x + 0.5 is exact in floating point when x >= 0.5 (same binade or 0.5 a multiple of its ulp)
    and below 0.5 the bin is 0 anyway, so truncating 63x + 0.5 and zeroing x < 0.5 is exact.
    """
    f = mag * mag.dtype.type(63)
    q = (f + f.dtype.type(0.5)).astype(np.uint8)
    q[f < 0.5] = 0
    return _hist64(q)


def _hist64(q: np.ndarray) -> np.ndarray:
    """Counts of the bin numbers 0..63 in a uint8 array (calcHist is 4x quicker than bincount,
    but counts in float32, exact only below 2^24 pixels)."""
    if q.ndim == 2 and q.size < 2**24:
        return cv2.calcHist([q], [0], None, [64], [0, 64]).ravel()
    return np.bincount(q.ravel(), minlength=64)


def _auto_thresholds(counts: np.ndarray, n_pixels: int) -> tuple[float, float]:
    """high = find(cumsum(counts) > 0.7*rows*cols, 1, 'first') / 64; low = 0.4 * high."""
    high = (int(np.argmax(np.cumsum(counts) > PERCENT_NOT_EDGES * n_pixels)) + 1) / 64.0
    return THRESHOLD_RATIO * high, high


def _filter_pair(src: np.ndarray, sigma: float, ddepth: int) -> tuple[np.ndarray, np.ndarray]:
    """(GX, GY) = (I *y gauss *x deriv, I *x gauss *y deriv), MATLAB 'conv' with replicate border.

    cv2 filters correlate, so the kernels are flipped, and for the even length n the anchor is
    n/2 - 1: output p then reads taps p + n/2 - k, which is what imfilter's 'conv' (kernel
    rotated, centre floor((n+1)/2)) does; `ndimage.convolve1d(mode='nearest')` agrees (tests).
    """
    gauss, deriv = matlab_kernels(sigma)
    ftype = np.float32 if ddepth == cv2.CV_32F else np.float64
    g = np.ascontiguousarray(gauss[::-1], dtype=ftype)
    d = np.ascontiguousarray(deriv[::-1], dtype=ftype)
    a = len(g) // 2 - 1
    gx = cv2.sepFilter2D(src, ddepth, d, g, anchor=(a, a), borderType=cv2.BORDER_REPLICATE)
    gy = cv2.sepFilter2D(src, ddepth, g, d, anchor=(a, a), borderType=cv2.BORDER_REPLICATE)
    return gx, gy


def smooth_gradient(img: np.ndarray, sigma: float = math.sqrt(2)) -> tuple[np.ndarray, np.ndarray]:
    """edge.m smoothGradient on the image as MATLAB sees it (single in [0, 1], or double)."""
    a = _as_unit_float(img)
    return _filter_pair(a, sigma, cv2.CV_64F if a.dtype == np.float64 else cv2.CV_32F)


def local_maxima(gx: np.ndarray, gy: np.ndarray, mag: np.ndarray, low: float = 0.0) -> np.ndarray:
    """edge.m cannyFindLocalMaxima over its 4 direction sectors, kept where mag > low.

    MATLAB's sectors, with (ix, iy) the gradient and d the tangent ratio in [0, 1]:
      1: |ix| > |iy|, signs differ:   E (1-d) + NE d  and  W (1-d) + SW d
      4: |ix| >= |iy|, same sign:     W (1-d) + NW d  and  E (1-d) + SE d
      2: |iy| >= |ix|, signs differ:  N (1-d) + NE d  and  S (1-d) + SW d
      3: |iy| > |ix|, same sign:      N (1-d) + NW d  and  S (1-d) + SE d
    (a zero component falls in sector 1 or 3 with d = 0, so its diagonal is never read). A
    pixel is a maximum where its magnitude is >= both interpolated neighbours, each computed
    with MATLAB's own expression so ties come out the same. Border pixels never are (MATLAB
    drops them), nor zero-gradient ones (no sector holds them). Only pixels above `low` are
    examined, which is where the time goes: they are a few percent of a clean frame.
    """
    h, w = mag.shape
    cand = mag > low
    cand[0, :] = cand[-1, :] = False
    cand[:, 0] = cand[:, -1] = False
    idx = np.flatnonzero(cand)
    m = mag.ravel()
    ix, iy = gx.ravel()[idx], gy.ravel()[idx]
    ax, ay = np.abs(ix), np.abs(iy)
    opp = (ix > 0) != (iy > 0)  # strictly opposite signs wherever d > 0
    horiz = (ax > ay) | ((ax == ay) & ~opp)  # sectors 1 and 4
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.minimum(ax, ay) / np.maximum(ax, ay)  # NaN at zero gradient: never a maximum
    one_d = d.dtype.type(1) - d
    # Flat offsets: E +1, W -1, N -w, S +w.
    off_a = np.where(horiz, 1, -w)
    off_da = np.where(opp, 1 - w, np.where(horiz, w + 1, -w - 1))
    off_db = np.where(opp, w - 1, np.where(horiz, -w - 1, w + 1))
    c = m[idx]
    ga = m[idx + off_a] * one_d + m[idx + off_da] * d
    gb = m[idx - off_a] * one_d + m[idx + off_db] * d
    out = np.zeros(mag.shape, dtype=bool)
    out.ravel()[idx[(c >= ga) & (c >= gb)]] = True
    return out


def hysteresis(weak: np.ndarray, strong: np.ndarray) -> np.ndarray:
    """bwselect(weak, strong pixels, 8): the 8-connected parts of `weak` holding a strong pixel."""
    weak = np.asarray(weak, dtype=bool)
    strong = np.asarray(strong, dtype=bool) & weak
    if not strong.any():
        return np.zeros_like(weak)
    n, labels = cv2.connectedComponents(weak.view(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    keep = np.zeros(n, dtype=bool)
    keep[labels[strong]] = True
    keep[0] = False
    return keep[labels]


def _is_flat(magmax: float, src: np.ndarray, ftype) -> bool:
    """A magnitude no bigger than the filters' rounding noise means an image with no step at all.

    Exact arithmetic gives 0 there (the derivative taps sum to 0); float32 accumulation leaves
    ~1e-8 that the normalisation would blow up into random thresholds. The bound, 128 eps
    max|I|, is far below a single grey level's response (~4e-4 for uint8 input).
    """
    return magmax <= 128 * np.finfo(ftype).eps * cv2.norm(src, cv2.NORM_INF)


def canny_matlab(img: np.ndarray, sigma: float = math.sqrt(2),
                 thresh=None) -> tuple[np.ndarray, tuple[float, float]]:
    """MATLAB R2012b `[BW, thresh] = edge(I, 'canny', thresh, sigma)` -> (edges bool, (low, high)).

    `img` is 2-D: uint8/uint16/bool/float32 are taken as single in [0, 1], float64 as is.
    """
    a = _as_unit_float(img)
    gx, gy = smooth_gradient(a, sigma)
    mag = np.hypot(gx, gy)
    magmax = mag.max()
    if _is_flat(magmax, a, a.dtype):
        mag[:] = 0
    elif magmax > 0:
        mag /= magmax
    low, high = select_thresholds(mag, thresh)
    weak = local_maxima(gx, gy, mag, low)
    return hysteresis(weak, weak & (mag > high)), (low, high)


def _fast_input(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    if img.ndim != 2 or img.size == 0:
        raise ValueError(f"canny: want a non-empty 2-D gray image, got shape {img.shape}")
    if img.dtype == np.bool_:
        return img.view(np.uint8)  # 0/1: the scale cancels in the normalisation
    if img.dtype in (np.uint8, np.uint16, np.float32):
        return img  # sepFilter2D reads these directly; the /255 cancels too
    if img.dtype == np.float64:
        return img.astype(np.float32)
    raise ValueError(f"canny: unsupported dtype {img.dtype}")


def canny_fast(img: np.ndarray, sigma: float = math.sqrt(2),
               thresh=None) -> tuple[np.ndarray, tuple[float, float]]:
    """MATLAB's filters and threshold rule, OpenCV's suppression and hysteresis.

    The gradients are MATLAB's (same kernels, replicate border) in float32, rescaled so the
    largest magnitude is 32000 and rounded to int16 for `cv2.Canny(dx, dy, ..., L2gradient=True)`,
    with the normalised thresholds scaled the same way. Differences from `canny_matlab`: OpenCV
    suppresses against whole neighbour pixels in 4 quantised directions (MATLAB interpolates), it
    breaks ties asymmetrically, and the int16 rounding moves magnitudes by up to 1/32000.
    """
    src = _fast_input(img)
    dx, dy = _filter_pair(src, sigma, cv2.CV_32F)
    mag = cv2.magnitude(dx, dy)
    magmax = float(mag.max())
    if _is_flat(magmax, src, np.float32):
        mag[:], magmax = 0, 0.0
    if thresh is None and magmax > 0:
        # round(63 mag/magmax) by convertScaleAbs: imhist's bin except that exact halves go to
        # even instead of up (a measure-zero difference).
        bins = cv2.convertScaleAbs(mag, alpha=63.0 / magmax)
        low, high = _auto_thresholds(_hist64(bins), mag.size)
    else:
        low, high = select_thresholds(mag, thresh)  # all-zero mag: bin 0 holds every pixel
    if magmax == 0:
        return np.zeros(src.shape, dtype=bool), (low, high)
    scale = _INT16_SCALE / magmax
    dx16 = cv2.multiply(dx, scale, dtype=cv2.CV_16S)
    dy16 = cv2.multiply(dy, scale, dtype=cv2.CV_16S)
    edges = cv2.Canny(dx16, dy16, low * _INT16_SCALE, high * _INT16_SCALE, L2gradient=True)
    # MATLAB never marks the outermost rows and columns (cannyFindLocalMaxima drops them).
    edges[0, :] = edges[-1, :] = 0
    edges[:, 0] = edges[:, -1] = 0
    return edges > 0, (low, high)  # Canny writes 255: a bool view would not be 0/1


def edge_f1(a: np.ndarray, b: np.ndarray, tol: int = 1) -> float:
    """F1 of edge map `a` against `b`, a pixel matching if the other map has one within `tol`.

    Precision counts `a` pixels near a `b` pixel, recall the reverse (Chebyshev distance, via a
    (2 tol + 1)^2 dilation); tol=0 is exact-pixel agreement. Two empty maps agree fully (1.0).
    """
    a = np.asarray(a, dtype=bool)
    b = np.asarray(b, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"edge_f1: shapes differ, {a.shape} vs {b.shape}")
    na, nb = int(a.sum()), int(b.sum())
    if na == 0 and nb == 0:
        return 1.0
    if na == 0 or nb == 0:
        return 0.0
    if tol > 0:
        k = np.ones((2 * tol + 1, 2 * tol + 1), np.uint8)
        a_near = cv2.dilate(a.view(np.uint8), k).view(bool)
        b_near = cv2.dilate(b.view(np.uint8), k).view(bool)
    else:
        a_near, b_near = a, b
    precision = np.count_nonzero(a & b_near) / na
    recall = np.count_nonzero(b & a_near) / nb
    if precision + recall == 0:
        return 0.0
    return 2 * precision * recall / (precision + recall)
