import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pickplace.vision.otsu import between_class_variance, graythresh, im2bw


def test_two_values_tie_over_the_whole_gap():
    # Every threshold 50..199 separates the two values equally well; MATLAB averages the
    # tied bins 51..200 (1-based) -> idx 125.5 -> level 124.5/255. OpenCV keeps the first (50).
    g = np.array([[50] * 8 + [200] * 8], np.uint8)
    level = graythresh(g)
    assert level == 124.5 / 255
    assert im2bw(g, level).tolist() == [[False] * 8 + [True] * 8]
    t, _ = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    assert t == 50


def test_three_levels_by_hand():
    # 50 % at 0, 30 % at 100, 20 % at 200. Split {0}|{100,200}: w = .5, means 0 and 140,
    # sigma_b^2 = .5*.5*140^2 = 4900. Split {0,100}|{200}: w = .8, means 37.5 and 200,
    # .8*.2*162.5^2 = 4225. The first wins for thresholds 0..99 -> mean 49.5.
    g = np.array([[0] * 50 + [100] * 30 + [200] * 20], np.uint8)
    sigma = between_class_variance(np.bincount(g.ravel(), minlength=256))
    assert np.isclose(sigma[0], 4900) and np.isclose(sigma[150], 4225)
    level = graythresh(g)
    assert level == 49.5 / 255
    bw = im2bw(g, level)
    assert not bw[0, :50].any() and bw[0, 50:].all()


def test_constant_and_empty_images_give_zero():
    assert graythresh(np.full((5, 5), 77, np.uint8)) == 0.0
    assert graythresh(np.zeros((0, 3), np.uint8)) == 0.0


def test_im2bw_rule_is_strictly_greater():
    g = np.array([[127, 128, 129]], np.uint8)
    assert im2bw(g, 128 / 255).tolist() == [[False, False, True]]


def test_agrees_with_opencv_without_ties():
    rng = np.random.default_rng(3)
    vals = np.concatenate([rng.normal(70, 15, 3000), rng.normal(180, 20, 2000)])
    g = np.clip(vals, 0, 255).astype(np.uint8).reshape(50, 100)
    t, _ = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    assert abs(graythresh(g) * 255 - t) <= 1


def brute_force_variance(values: np.ndarray, t: int) -> float:
    """w0 w1 (mu1 - mu0)^2 with class 0 = values <= t, straight from the definition."""
    v = values.astype(np.float64)
    lo, hi = v[v <= t], v[v > t]
    if lo.size == 0 or hi.size == 0:
        return -1.0
    w0, w1 = lo.size / v.size, hi.size / v.size
    return w0 * w1 * (hi.mean() - lo.mean()) ** 2


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 255), min_size=2, max_size=60))
def test_level_maximises_between_class_variance(values):
    g = np.array([values], np.uint8)
    level = graythresh(g)
    brute = np.array([brute_force_variance(g, t) for t in range(256)])
    if brute.max() <= 0:  # one grey value: nothing to split
        assert level == 0.0
        return
    sigma = between_class_variance(np.bincount(g.ravel(), minlength=256))
    tied = np.flatnonzero(sigma == np.nanmax(sigma))
    # MATLAB's maximum is the true maximum, and the level is the mean of its tied bins.
    assert np.all(np.abs(brute[tied] - brute.max()) <= 1e-9 * brute.max())
    assert level == tied.mean() / 255
