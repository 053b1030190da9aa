import numpy as np
import pytest
import torch
import torch.nn.functional as F

from pickplace.vision.preprocess import (
    center_model2,
    contributions,
    imresize_bicubic,
    preprocess,
    resize_model1,
)


def test_contributions_4_to_2_by_hand():
    # scale 1/2, antialiased: h(x) = cubic(x/2)/2 over 8 taps. Output 1 sits at u = 1.5; taps
    # -3..6 at distances 4.5..-4.5 weigh 0, -3/256, -9/256, 29/256, 111/256 (x2, mirrored).
    w, ind = contributions(4, 2, 0.5)
    taps = np.array([0, -3, -9, 29, 111, 111, 29, -9, -3, 0]) / 256
    assert np.allclose(w[0], taps, atol=0) and np.allclose(w[1], taps, atol=0)
    assert ind[0].tolist() == [0, 0, 0, 0, 0, 1, 2, 3, 3, 3]  # 1-based -3..6 clamped, 0-based


def test_imresize_4x4_to_2x2_by_hand():
    # Folding the clamped taps: row 1 = 0.5 a + 111/256 b + 29/256 c - 12/256 d (row 2 mirrored).
    wm = np.array([[128, 111, 29, -12], [-12, 29, 111, 128]]) / 256
    a = np.arange(16, dtype=np.float64).reshape(4, 4)
    out = imresize_bicubic(a, (2, 2))
    assert np.allclose(out, wm @ a @ wm.T, atol=1e-14)
    # On the ramp 4i + j every output is 4 r_i + r_j with r = W @ [0, 1, 2, 3].
    r = wm @ np.arange(4)
    assert np.allclose(r, [0.51953125, 2.48046875]) and np.isclose(out[0, 0], 5 * r[0])
    # Later releases mirror instead: taps at -2, -1 fold onto c and b, not a.
    mirror = imresize_bicubic(a, (2, 2), border="mirror")
    wm2 = np.array([[140, 102, 26, -12], [-12, 26, 102, 140]]) / 256
    assert np.allclose(mirror, wm2 @ a @ wm2.T, atol=1e-14)


def test_upscale_by_hand():
    # 1x2 -> 1x4, scale 2 (no widening): outputs at u = .75, 1.25, 1.75, 2.25 with Keys taps
    # -3/128, 29/128, 111/128, -9/128 -> [137a - 9b, 102a + 26b, ...] / 128.
    out = imresize_bicubic(np.array([[0.0, 1.0]]), (1, 4))
    assert np.allclose(out, [[-9 / 128, 26 / 128, 102 / 128, 137 / 128]], atol=1e-15)
    u8 = imresize_bicubic(np.array([[0, 100]], np.uint8), (1, 4))
    assert u8.dtype == np.uint8 and u8.tolist() == [[0, 20, 80, 107]]  # -7.03 clipped, 20.31 ...


def test_constant_stays_constant():
    assert (imresize_bicubic(np.full((35, 18), 77, np.uint8), (20, 20)) == 77).all()
    assert np.allclose(imresize_bicubic(np.full((9, 31), 0.3), (20, 7)), 0.3, atol=1e-14)


@pytest.mark.parametrize("shape", [(20, 20), (13, 17), (80, 70), (40, 60)])
def test_agrees_with_torch_away_from_borders(shape):
    # torch (like PIL) drops out-of-range taps and renormalises; MATLAB clamps them onto the edge
    # pixels. Inside, both are the same antialiased Keys a = -0.5 sum.
    a = np.random.default_rng(0).random((40, 30))
    ours = imresize_bicubic(a, shape)
    ref = F.interpolate(torch.from_numpy(a)[None, None], size=shape, mode="bicubic",
                        antialias=True, align_corners=False)[0, 0].numpy()
    b = 4
    assert np.abs(ours - ref)[b:-b, b:-b].max() < 1e-12
    assert np.abs(ours - ref).max() < 0.05  # only the border rows and columns differ


def test_model2_paper_example():
    # A crop 35 wide and 18 high: only the width exceeds 20 -> content 18 x 20, centred:
    # one white row above (row 0) and one below (row 19).
    crop = np.tile(np.linspace(0, 200, 35).astype(np.uint8), (18, 1))
    out = center_model2(crop)
    assert out.shape == (20, 20) and out.dtype == np.float32
    assert (out[0] == 1.0).all() and (out[19] == 1.0).all()
    want = imresize_bicubic(crop, (18, 20)).astype(np.float32) / 255
    assert np.allclose(out[1:19], want)
    aspect = center_model2(crop, keep_aspect=True)  # 35 x 18 * 20/35 -> 20 x 10 (10.29)
    assert (aspect[:5] == 1.0).all() and (aspect[15:] == 1.0).all() and (aspect[5:15] < 1).any()


def test_model2_small_crop_is_pasted_unchanged_extra_margin_low_right():
    crop = np.zeros((7, 5), np.uint8)
    out = center_model2(crop)
    rows, cols = np.nonzero(out == 0.0)
    # (20-7)//2 = 6 rows above, 7 below; (20-5)//2 = 7 columns left, 8 right.
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (6, 12, 7, 11)
    assert out.sum() == 400 - 35


def test_model1_and_dispatch():
    crop = np.full((30, 50), 51, np.uint8)
    m1 = resize_model1(crop)
    assert m1.shape == (20, 20) and m1.dtype == np.float32 and np.allclose(m1, 0.2)
    assert np.array_equal(preprocess(crop, "resize"), m1)
    assert np.array_equal(preprocess(crop, "center"), center_model2(crop))
    bgr = np.zeros((10, 10, 3), np.uint8)
    bgr[:, :, 2] = 255  # red -> grey 76
    assert np.allclose(preprocess(bgr, "center")[5, 5], 76 / 255)
    with pytest.raises(ValueError, match="method"):
        preprocess(crop, "crop")
    with pytest.raises(ValueError, match="empty"):
        preprocess(np.zeros((0, 4), np.uint8))


def _loop_reference(img, out_shape):
    """imresize's two passes summed tap by tap in a Python loop, as the mex does."""
    rows, cols = out_shape
    out = img.astype(np.float64)
    scales = (rows / img.shape[0], cols / img.shape[1])
    for dim in np.argsort(scales, kind="stable"):
        n_out = (rows, cols)[dim]
        w, ind = contributions(out.shape[dim], n_out, scales[dim], True, "clamp")
        src = np.moveaxis(out, dim, 0)
        acc = np.zeros((n_out,) + src.shape[1:])
        for k in range(w.shape[1]):
            acc += w[:, k, None] * src[ind[:, k]]
        out = np.moveaxis(acc, 0, dim)
        if img.dtype == np.uint8:
            out = np.clip(np.floor(out + 0.5), 0, 255)
    return out.astype(np.uint8) if img.dtype == np.uint8 else out


def test_one_call_sum_is_bit_for_bit_the_tap_loop():
    rng = np.random.default_rng(0)
    for t in range(400):
        h, w = (int(v) for v in rng.integers(2, 80, 2))
        img = rng.integers(0, 256, (h, w)).astype(np.uint8)
        if t % 2:
            img = rng.random((h, w)) * 255
        assert np.array_equal(imresize_bicubic(img, (20, 20)), _loop_reference(img, (20, 20)))
