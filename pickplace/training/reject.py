"""Reject thresholds from the cross-validation predictions: what makes a detection "neither".

A crop is called class k only when k is its largest output and p_k >= the class's threshold;
otherwise it is OTHER and the robot leaves it on the table. Each class's threshold is the lowest
that still reaches the target precision on the out-of-fold predictions of the training crops (so
it keeps the most parts), measured only where the crop's target for k is known: on partscounter a
blob on a resistor frame is not known to be no capacitor, so it cannot count against CAP. The
held-out predictions were never trained on, and no test split is looked at.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Threshold:
    """One class's operating point on the CV predictions."""

    threshold: float
    precision: float  # of the crops called k at the threshold (known targets), the share that is k
    recall: float  # of the crops that are k, the share called k
    called: int
    positives: int
    reached: bool  # the target precision was reachable; else the most precise point is kept

    def row(self) -> dict:
        return asdict(self)


def curve(prob: np.ndarray, t: np.ndarray, k: int) -> tuple[np.ndarray, ...]:
    """(thresholds descending, precision, recall, crops called) of class k at every distinct cut.

    `prob` (n, K) outputs, `t` (n, K) targets 1/0/NaN. At threshold s the crops called k are those
    whose largest output is k with p_k >= s; precision counts those with a known target for k.
    """
    known = ~np.isnan(t[:, k])
    is_k = np.nan_to_num(t[:, k], nan=0.0) >= 1
    top = prob.argmax(1) == k if len(prob) else np.zeros(0, bool)
    cand = top & known
    order = np.argsort(-prob[cand, k], kind="stable")
    s = prob[cand, k][order]
    hit = is_k[cand][order]
    tp, n = np.cumsum(hit), np.arange(1, len(hit) + 1)
    last = np.r_[s[1:] != s[:-1], True] if len(s) else np.zeros(0, bool)  # ties cut together
    pos = max(int(is_k.sum()), 1)
    return s[last], tp[last] / n[last], tp[last] / pos, n[last]


def choose(prob: np.ndarray, t: np.ndarray, classes: list[str], precision: float) -> dict:
    """{class: Threshold} reaching `precision` on the CV predictions, recall as high as it goes."""
    out = {}
    for k, c in enumerate(classes):
        s, p, r, n = curve(prob, t, k)
        positives = int((np.nan_to_num(t[:, k], nan=0.0) >= 1).sum())
        if not len(s):
            out[c] = Threshold(1.0, float("nan"), 0.0, 0, positives, False)
            continue
        ok = np.nonzero(p >= precision)[0]
        # Lowest threshold (the last cut, most recall) that still reaches the precision; if none
        # does, the most precise cut, the one with the most recall among equals.
        i = int(ok[-1]) if len(ok) else int(np.flatnonzero(p == p.max())[-1])
        out[c] = Threshold(float(s[i]), float(p[i]), float(r[i]), int(n[i]), positives,
                           bool(len(ok)))
    return out
