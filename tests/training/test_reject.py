"""Reject thresholds from CV outputs: the lowest one reaching the precision, on known pairs."""

import numpy as np
import pytest

from pickplace.training.reject import choose, curve

NAN = np.nan


def test_curve_counts_only_known_targets_of_crops_whose_top_output_is_the_class():
    prob = np.array([[0.9, 0.1], [0.8, 0.3], [0.7, 0.2], [0.6, 0.65], [0.4, 0.1], [0.3, 0.2]])
    t = np.array([[1, 0], [0, NAN], [NAN, NAN], [1, 0], [1, 0], [0, 0]], float)
    s, p, r, n = curve(prob, t, 0)
    # Top output CAP with a known CAP target: rows 0, 1, 4, 5 (row 2 unknown, row 3 is RES-top).
    assert s.tolist() == [0.9, 0.8, 0.4, 0.3]
    assert p.tolist() == [1.0, 0.5, pytest.approx(2 / 3), 0.5]
    assert r.tolist() == [pytest.approx(1 / 3), pytest.approx(1 / 3), pytest.approx(2 / 3),
                          pytest.approx(2 / 3)]  # 3 CAP crops, one of them (row 3) RES-top
    assert n.tolist() == [1, 2, 3, 4]


def test_choose_takes_the_lowest_threshold_that_reaches_the_precision():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0.5, 1.0, 200)
    neg = rng.uniform(0.0, 0.8, 200)  # negatives overlap the positives below 0.8
    prob = np.c_[np.r_[pos, neg], np.zeros(400)]
    t = np.c_[np.r_[np.ones(200), np.zeros(200)], np.zeros(400)]
    th = choose(prob, t, ["CAP", "RES"], 0.95)["CAP"]
    assert th.reached and th.precision >= 0.95 and th.positives == 200
    above = prob[:, 0] >= th.threshold
    assert np.mean(t[above, 0]) == pytest.approx(th.precision)
    assert th.recall == pytest.approx(np.mean(pos >= th.threshold))
    lower = prob[:, 0][prob[:, 0] < th.threshold].max()
    assert np.mean(t[prob[:, 0] >= lower, 0]) < 0.95  # one cut lower misses the target
    # An unreachable precision keeps the most precise cut and says so.
    bad = choose(prob, np.c_[np.r_[np.zeros(399), 1.0], np.zeros(400)], ["CAP", "RES"], 0.95)
    assert not bad["CAP"].reached
    # No crop is ever RES-top: nothing called, threshold 1.
    assert bad["RES"].called == 0 and bad["RES"].threshold == 1.0
