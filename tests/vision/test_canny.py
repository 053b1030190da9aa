import math

import cv2
import numpy as np
import pytest
from scipy import ndimage

from pickplace.vision import canny as C
from pickplace.vision.canny import (
    canny_fast,
    canny_matlab,
    edge_f1,
    hysteresis,
    matlab_kernels,
    select_thresholds,
    smooth_gradient,
)


def test_kernels():
    g, d = matlab_kernels()
    assert g.size == d.size == 16  # 8 * ceil(sqrt 2)
    assert matlab_kernels(1.0)[0].size == 8 and matlab_kernels(2.5)[0].size == 24
    assert math.isclose(g.sum(), 1.0, abs_tol=1e-15)
    assert np.allclose(g, g[::-1], atol=0) and np.allclose(d, -d[::-1], atol=1e-17)
    assert math.isclose(d[d > 0].sum(), 1.0) and math.isclose(d[d < 0].sum(), -1.0)
    # Taps sit at x = -7.5..7.5: neighbouring Gaussian taps at 0.5 and 1.5 differ by exp(2/4).
    assert math.isclose(g[8] / g[9], math.exp(0.5))
    # The derivative is MATLAB's gradient() of the Gaussian, rescaled: one-sided at the ends,
    # central inside, all by one factor (the halves are mirror images).
    raw = [g[1] - g[0]] + [(g[i + 1] - g[i - 1]) / 2 for i in range(1, 15)] + [g[15] - g[14]]
    assert np.allclose(d / np.array(raw), d[3] / raw[3], rtol=1e-12)
    assert d[0] > 0  # conv kernel: positive taps first, so rising intensity gives +GX


def imfilter_conv_replicate(a: np.ndarray, h: np.ndarray, axis: int) -> np.ndarray:
    """imfilter(a, h, 'conv', 'replicate') along one axis, by its definition: rotate the kernel,
    correlate with the centre at floor((n+1)/2) (1-based)."""
    hr = h[::-1]
    c0 = (len(h) + 1) // 2 - 1
    a = np.moveaxis(a, axis, 0).astype(np.float64)
    n = a.shape[0]
    out = np.zeros_like(a)
    for p in range(n):
        for t in range(len(h)):
            out[p] += hr[t] * a[min(max(p + t - c0, 0), n - 1)]
    return np.moveaxis(out, 0, axis)


def test_gradient_matches_imfilter_conv_definition():
    rng = np.random.default_rng(0)
    img = rng.random((12, 21))
    g, d = matlab_kernels()
    want_gx = imfilter_conv_replicate(imfilter_conv_replicate(img, g, 0), d, 1)
    want_gy = imfilter_conv_replicate(imfilter_conv_replicate(img, g, 1), d, 0)
    gx, gy = smooth_gradient(img)  # float64 in, float64 math
    assert np.allclose(gx, want_gx, atol=1e-14) and np.allclose(gy, want_gy, atol=1e-14)
    # scipy's convolve1d(mode='nearest') is the same operation.
    sx = ndimage.convolve1d(ndimage.convolve1d(img, g, axis=0, mode="nearest"), d, axis=1,
                            mode="nearest")
    assert np.allclose(sx, want_gx, atol=1e-14)
    # uint8 goes through im2single (x / 255) and single-precision filtering.
    u8 = (img * 255).astype(np.uint8)
    gx32, _ = smooth_gradient(u8)
    ref = imfilter_conv_replicate(imfilter_conv_replicate(u8 / 255.0, g, 0), d, 1)
    assert gx32.dtype == np.float32 and np.allclose(gx32, ref, atol=1e-6)


def test_threshold_rule_on_a_known_histogram():
    # 60 zeros, 15 at 0.1 (bin floor(6.3 + .5) = 6, 1-based 7), 25 ones: the cumulative count
    # first exceeds 70 at bin 7 -> high = 7/64, low = 0.4 * 7/64.
    mag = np.array([0.0] * 60 + [0.1] * 15 + [1.0] * 25, np.float32).reshape(10, 10)
    low, high = select_thresholds(mag)
    assert high == 7 / 64 and low == 0.4 * 7 / 64
    # Exactly 70 % in bin 1 is not "more than" 70 %: the rule moves on to the next bin (64).
    mag = np.array([0.0] * 70 + [1.0] * 30, np.float32).reshape(10, 10)
    assert select_thresholds(mag) == (0.4, 1.0)
    assert select_thresholds(mag, 0.5) == (0.2, 0.5)
    assert select_thresholds(mag, [0.1, 0.3]) == (0.1, 0.3)
    for bad in (1.0, [0.3, 0.1], [0.1, 1.0]):
        with pytest.raises(ValueError, match="thresh"):
            select_thresholds(mag, bad)


def test_imhist_binning_is_exact():
    rng = np.random.default_rng(5)
    m = rng.random((300, 300)).astype(np.float32)
    m.ravel()[:63] = (np.arange(63, dtype=np.float32) + 0.5) / 63  # values at the bin edges
    want = np.bincount(np.floor((m * np.float32(63)).astype(np.float64) + 0.5).astype(int).ravel(),
                       minlength=64)
    assert (C._imhist64(m) == want).all()


def square(n=30, lo=8, hi=20):
    img = np.zeros((n, n), np.uint8)
    img[lo:hi, lo:hi] = 255
    return img


def test_square_edges_lie_on_its_border_and_are_thin():
    img = square()
    edges, _ = canny_matlab(img)
    near = np.zeros_like(edges)
    near[7:21, 7:21] = True
    near[9:18, 9:18] = False  # the square's step is between 7|8 and 19|20
    assert edges.any() and not (edges & ~near).any()
    # MATLAB's even 16-tap filter centres output p at p + 1/2, so each edge sits on the
    # lower-index side of its step: row 7 above the square, row 19 its own last row.
    assert edges[7, 9:18].all() and edges[19, 9:18].all()
    assert edges[9:18, 7].all() and edges[9:18, 19].all()
    # One pixel thick: a single edge pixel per column along the top and bottom sides.
    assert (edges[:14, 9:18].sum(axis=0) == 1).all() and (edges[14:, 9:18].sum(axis=0) == 1).all()
    blocks = edges[:-1, :-1] & edges[1:, :-1] & edges[:-1, 1:] & edges[1:, 1:]
    assert not blocks.any()


def test_fast_matches_on_the_square_and_inputs_types_agree():
    img = square()
    edges, th = canny_matlab(img)
    fast, th_fast = canny_fast(img)
    assert th_fast == th and (fast == edges).all()
    # bool 0/1 and uint8 0/255 give the same map: the magnitude is normalised by its maximum.
    assert (canny_matlab(img > 0)[0] == edges).all() and (canny_fast(img > 0)[0] == edges).all()


def test_constant_image_has_no_edges():
    # Float rounding leaves ~1e-8 gradients on a flat image; they must not be normalised into
    # thresholds: every magnitude is 0, so bin 1 holds all pixels and high = 1/64.
    for flat in (np.full((16, 16), 99, np.uint8), np.full((16, 16), 0.37)):
        for fn in (canny_matlab, canny_fast):
            edges, th = fn(flat)
            assert not edges.any() and th == (0.4 / 64, 1 / 64)


def test_hysteresis_keeps_chains_touching_a_strong_pixel():
    weak = np.zeros((8, 10), bool)
    weak[1, 1] = weak[2, 2] = weak[3, 3] = weak[3, 4] = True  # a diagonal (8-connected) chain
    weak[6, 8] = True  # isolated weak pixel
    weak[5, 0] = weak[6, 0] = True  # weak pair with no strong pixel
    strong = np.zeros_like(weak)
    strong[1, 1] = True
    strong[0, 9] = True  # strong but not weak: bwselect can only pick weak-map objects
    out = hysteresis(weak, strong)
    want = np.zeros_like(weak)
    want[1, 1] = want[2, 2] = want[3, 3] = want[3, 4] = True
    assert (out == want).all()
    assert not hysteresis(weak, np.zeros_like(weak)).any()


def shapes(noise: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full((240, 320), 230.0)
    cv2.rectangle(img, (20, 30), (90, 80), 60, -1)
    cv2.ellipse(img, (200, 70), (50, 25), 30, 0, 360, 120, -1)
    cv2.circle(img, (90, 170), 35, 30, -1)
    cv2.fillPoly(img, [np.array([[180, 140], [300, 150], [250, 220]], np.int32)], 160)
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    return np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)


def test_fast_agrees_with_matlab_on_shapes_with_noise():
    img = shapes(noise=2.0)
    ref, th = canny_matlab(img)
    fast, th_fast = canny_fast(img)
    assert th_fast == th
    f1_tol, f1_exact = edge_f1(fast, ref, tol=1), edge_f1(fast, ref, tol=0)
    print(f"canny_fast vs canny_matlab: F1 {f1_tol:.3f} (1 px), {f1_exact:.3f} (exact)")
    assert f1_tol >= 0.9 and f1_exact >= 0.85


def test_edge_f1_by_hand():
    a = np.zeros((10, 10), bool)
    a[5, 1:9] = True  # 8 pixels
    b = np.roll(a, 1, axis=0)  # the same line one row lower
    assert edge_f1(a, a) == 1.0 and edge_f1(a, b, tol=0) == 0.0 and edge_f1(a, b, tol=1) == 1.0
    half = a.copy()
    half[5, 5:9] = False  # 4 of a's 8 pixels: precision 1, recall 0.5 -> F1 2/3
    assert math.isclose(edge_f1(half, a, tol=0), 2 / 3)
    empty = np.zeros_like(a)
    assert edge_f1(empty, empty) == 1.0 and edge_f1(a, empty) == 0.0
