import cv2
import numpy as np
import pytest

from pickplace.vision.grayscale import MATLAB_WEIGHTS, rgb2gray


def bgr(r, g, b):
    return np.array([[[b, g, r]]], np.uint8)


def test_weights_are_matlabs_inverse_ntsc_row():
    t = np.linalg.inv([[1.0, 0.956, 0.621], [1.0, -0.272, -0.647], [1.0, -1.106, 1.703]])
    assert np.allclose(t[0], MATLAB_WEIGHTS, rtol=0, atol=1e-15)


@pytest.mark.parametrize("rgb, want", [
    ((255, 0, 0), 76),  # 0.298936 * 255 = 76.229
    ((0, 255, 0), 150),  # 149.696
    ((0, 0, 255), 29),  # 29.075
    ((10, 20, 30), 18),  # 2.98936 + 11.74086 + 3.42063 = 18.151
    ((255, 255, 255), 255),  # weights sum to 1 - 1e-15: 254.9999... rounds to 255
    ((0, 0, 0), 0),
])
def test_hand_pixels_matlab(rgb, want):
    out = rgb2gray(bgr(*rgb))
    assert out.dtype == np.uint8 and out.shape == (1, 1) and out[0, 0] == want


def test_channel_order_is_bgr():
    # R and B swapped give different grey: the function must read index 2 as red.
    assert rgb2gray(bgr(200, 0, 0))[0, 0] == 60  # 59.79
    assert rgb2gray(bgr(0, 0, 200))[0, 0] == 23  # 22.80


def test_paper_weights():
    # 0.2989*101 + 0.5870*17 + 0.1140*3 = 30.1889 + 9.979 + 0.342 = 40.5099 -> 41 (not 40)
    assert rgb2gray(bgr(101, 17, 3), weights="paper")[0, 0] == 41
    with pytest.raises(ValueError, match="weights"):
        rgb2gray(bgr(1, 2, 3), weights="ntsc")


def test_cvtcolor_differs_by_at_most_one():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    diff = rgb2gray(img).astype(int) - cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(int)
    assert np.abs(diff).max() <= 1
