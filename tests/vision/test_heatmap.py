"""Heatmap targets (peaks at the right cells, masked channels) and the decoder (known maps give
known boxes), the learned detector's two pure halves."""

from __future__ import annotations

import numpy as np

from pickplace.vision.heatmap import STRIDE, box_of, build_targets, decode, out_shape

NAN = np.nan
SPREAD = 0.54  # configs/task/detect.yaml task.peak_spread


def test_a_peak_of_one_sits_at_each_centre_cell_of_its_class_channel():
    boxes = np.array([[40, 20, 16, 8], [100, 60, 10, 30]], float)  # centres (48, 24), (105, 75)
    t = build_targets((128, 160), boxes, np.array([0, 1]), np.array([30.0, NAN]),
                      np.array([True, True]), 2, SPREAD)
    assert t.heat.shape == (2, 32, 40)
    assert t.heat[0, 6, 12] == 1.0 and t.heat[1, 18, 26] == 1.0  # 48/4=12, 24/4=6; 105/4=26.25
    assert t.heat[0].max() == 1.0 and (t.heat[0] == 1).sum() == 1
    assert t.heat[1, 6, 12] < 1e-3  # the other class's channel has nothing there
    # the regressions at the centre cells: offset, log size, doubled angle
    np.testing.assert_allclose(t.reg[:, 6, 12], [0, 0, np.log(16), np.log(8),
                                                 np.sin(np.radians(60)), np.cos(np.radians(60))],
                               atol=1e-6)
    np.testing.assert_allclose(t.reg[:4, 18, 26], [0.25, 0.75, np.log(10), np.log(30)], atol=1e-6)
    assert t.reg_mask.sum() == 2 and t.reg_mask[6, 12] == 1 and t.reg_mask[18, 26] == 1
    assert t.angle_mask.sum() == 1 and t.angle_mask[6, 12] == 1  # the real box has no angle


def test_a_gaussian_falls_off_from_the_peak_and_is_longer_along_a_long_body():
    t = build_targets((128, 128), np.array([[20, 56, 88, 16]], float), np.array([1]),
                      np.array([0.0]), np.array([True, True]), 2, SPREAD)
    h = t.heat[1]
    iy, ix = np.unravel_index(h.argmax(), h.shape)
    assert (iy, ix) == (16, 16)
    assert 0 < h[iy, ix + 3] < 1 and h[iy, ix + 3] > h[iy + 3, ix]  # wide box: wider along x


def test_partial_labels_mask_a_channel_and_other_parts_draw_no_peak():
    boxes = np.array([[10, 10, 12, 12], [60, 60, 12, 12]], float)
    t = build_targets((96, 96), boxes, np.array([0, -1]), np.array([NAN, NAN]),
                      np.array([True, False]), 2, SPREAD)
    np.testing.assert_array_equal(t.channel_mask, [1.0, 0.0])  # RES is not labelled in full here
    assert t.heat[:, 16, 16].max() < 1e-3  # the OTHER part (cls -1) is background for both
    assert t.reg_mask.sum() == 1


def test_centres_off_the_input_are_skipped():
    t = build_targets((64, 64), np.array([[70, 10, 8, 8], [-20, 10, 8, 8]], float),
                      np.array([0, 0]), np.array([NAN, NAN]), np.array([True, True]), 2, SPREAD)
    assert t.heat.max() == 0 and t.reg_mask.sum() == 0


def test_out_shape_rounds_up():
    assert out_shape(360, 640) == (90, 160) and out_shape(361, 641) == (91, 161)


def _maps(objs, k=2, shape=(40, 50)):
    heat = np.zeros((k,) + shape, np.float32)
    reg = np.zeros((6,) + shape, np.float32)
    for cls, (y, x), score, (ox, oy), (w, h), ang in objs:
        heat[cls, y, x] = score
        reg[:, y, x] = (ox, oy, np.log(w), np.log(h), np.sin(np.radians(2 * ang)),
                        np.cos(np.radians(2 * ang)))
    return heat, reg


def test_a_known_heatmap_decodes_to_the_known_boxes():
    heat, reg = _maps([(0, (10, 20), 0.9, (0.5, 0.25), (24, 12), 30.0),
                       (1, (30, 5), 0.6, (0.0, 0.0), (8, 40), 120.0)])
    dets = decode(heat, reg, np.array([0.5, 0.5]))
    assert [d["cls"] for d in dets] == [0, 1]  # strongest first
    a, b = dets
    np.testing.assert_allclose(a["center"], ((20 + 0.5) * STRIDE, (10 + 0.25) * STRIDE))
    np.testing.assert_allclose(a["size"], (24, 12), rtol=1e-5)
    assert abs(a["angle_deg"] - 30.0) < 1e-3 and abs(b["angle_deg"] - 120.0) < 1e-3
    assert abs(a["score"] - 0.9) < 1e-6
    np.testing.assert_allclose(b["center"], (5 * STRIDE, 30 * STRIDE))
    # the frame's pixels: input pixels divided by the scale
    half = decode(heat, reg, np.array([0.5, 0.5]), scale=0.5)
    np.testing.assert_allclose(half[0]["center"], (164.0, 82.0))
    np.testing.assert_allclose(half[0]["size"], (48, 24), rtol=1e-5)


def test_thresholds_are_per_class_and_a_peak_lit_in_two_channels_is_one_detection():
    heat, reg = _maps([(0, (10, 20), 0.45, (0, 0), (10, 10), 0.0),
                       (1, (30, 5), 0.45, (0, 0), (10, 10), 0.0)])
    assert [d["cls"] for d in decode(heat, reg, np.array([0.4, 0.5]))] == [0]
    heat[1, 10, 20] = 0.7  # the same cell, stronger as RES
    dets = decode(heat, reg, np.array([0.4, 0.4]))
    assert len(dets) == 2 and dets[0]["cls"] == 1 and dets[0]["center"] == (80.0, 40.0)
    np.testing.assert_allclose(dets[0]["probs"], [0.45, 0.7], atol=1e-6)


def test_a_neighbouring_weaker_cell_is_suppressed_but_a_cell_two_away_is_not():
    heat, reg = _maps([(0, (10, 10), 0.9, (0, 0), (10, 10), 0.0),
                       (0, (10, 11), 0.8, (0, 0), (10, 10), 0.0),
                       (0, (10, 13), 0.7, (0, 0), (10, 10), 0.0)])
    dets = decode(heat, reg, np.array([0.3, 0.3]))
    assert [round(d["score"], 2) for d in dets] == [0.9, 0.7]


def test_box_of_stays_inside_the_frame():
    assert box_of((5.0, 5.0), (20.0, 10.0), 100, 50) == (0, 0, 15, 10)
    assert box_of((98.0, 48.0), (10.0, 10.0), 100, 50) == (93, 43, 7, 7)
    assert box_of((50.5, 20.5), (0.1, 0.1), 100, 50) == (50, 20, 1, 1)


def test_a_smaller_peak_spread_narrows_the_peak_along_a_long_body_only_down_to_min_sigma():
    box = np.array([[20, 56, 88, 16]], float)  # 22 x 4 cells: peak at (16, 16)
    h = {s: build_targets((128, 128), box, np.array([1]), np.array([0.0]),
                          np.array([True, True]), 2, s).heat[1] for s in (0.54, 0.3)}
    assert h[0.3][16, 16] == h[0.54][16, 16] == 1.0
    assert h[0.3][16, 18] < h[0.54][16, 18] - 0.3  # two cells along: 0.19 vs 0.60
    assert h[0.3][17, 16] == h[0.54][17, 16]  # across a 4-cell body both spreads sit at MIN_SIGMA
