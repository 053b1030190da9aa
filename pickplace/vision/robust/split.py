"""Touching bodies, cut apart: by their separate cores, at the dents of their joint outline, or
at the necks of their distance transform. Pure functions over one blob's crop mask (bool).
"""

from __future__ import annotations

import cv2
import numpy as np


def split_by_cores(mask: np.ndarray, cores: np.ndarray) -> list[np.ndarray]:
    """A blob holding two or more separate cores, cut between them (each pixel to its nearest).

    A dark can and a beige resistor end to end leave no dent and no neck, but two cores.
    """
    c = (cores & mask).view(np.uint8)
    n, _ = cv2.connectedComponents(c, connectivity=8, ltype=cv2.CV_32S)
    if n <= 2:
        return [mask]
    _, near = cv2.distanceTransformWithLabels(1 - c, cv2.DIST_L2, 5,
                                              labelType=cv2.DIST_LABEL_CCOMP)
    ids = np.unique(near[c.view(bool)])
    return [mask & (near == k) for k in ids]


def cut_at_dents(mask: np.ndarray, min_dent: float, min_area: float, min_solidity: float = 0.0,
                 min_waist: float = np.inf, max_solidity: float = 1.0,
                 one_body: float = np.inf, depth: int = 0) -> list[np.ndarray]:
    """Split a blob into bodies by cutting from its deepest dent (convexity defect).

    One body is nearly convex; two touching bodies leave a dent where they meet, however they
    meet (side by side, end to end, in a V or a T), even where the distance transform has no
    neck. A dent `min_dent` px deep is cut: to a second dent of at least half that depth facing
    it (the waist of a pair), else straight inward, away from the hull edge that bridges the
    dent, until the ray leaves the blob. Two facing dents of half that depth are also cut when
    together they are `min_waist` px deep. A cut stands when it leaves two pieces of at least
    `min_area` px, each at least `min_solidity` convex (a cut that leaves shards was the dent
    of one odd body, such as a can's dark ring around its light top); each piece is cut again.
    A lone dent (no partner) in a blob of at most `one_body` px that is at least `max_solidity`
    convex is a notch in one body, not a meeting of two, and is left alone.
    """
    dents = dents_of(mask, min_dent / 2) if depth <= 4 else []
    if not dents:
        return [mask]
    d1, start, inward = dents[0]
    partner = _partner(mask, start, dents[1:], min_dent / 2)
    if partner is not None and d1 + partner[0] >= min_waist:
        end = partner[1]
    elif d1 >= min_dent and (partner is not None or np.count_nonzero(mask) > one_body
                             or solidity(mask) < max_solidity):
        end = _ray_end(mask, start, inward) if partner is None else partner[1]
    else:
        return [mask]
    cut = mask.astype(np.uint8)
    a, b = (tuple(int(round(v)) for v in p) for p in (start, end))
    cv2.line(cut, a, b, 0, thickness=2, lineType=cv2.LINE_8)  # 2 px: no diagonal leak
    n, lab = cv2.connectedComponents(cut, connectivity=8, ltype=cv2.CV_32S)
    areas = np.bincount(lab.ravel(), minlength=n)
    big = [k for k in range(1, n) if areas[k] >= min_area]
    if len(big) < 2:
        return [mask]
    pieces = _regrow([lab == k for k in big], mask)
    if min(solidity(p) for p in pieces) < min_solidity:
        return [mask]
    return [q for piece in pieces
            for q in cut_at_dents(piece, min_dent, min_area, min_solidity, min_waist,
                                 max_solidity, one_body, depth + 1)]


def _partner(mask: np.ndarray, start: np.ndarray, others, min_depth: float):
    """(depth, point) of the nearest other dent at least `min_depth` deep whose straight link
    stays inside the blob, or None."""
    best, best_d = None, np.inf
    for depth, far, _ in others:
        d = float(np.hypot(*(far - start)))
        if depth < min_depth or d >= best_d or d < 2:
            continue
        t = np.linspace(0, 1, max(int(d * 2), 2))[1:-1, None]
        pts = np.rint(start + t * (far - start)).astype(int)
        if mask[pts[:, 1], pts[:, 0]].mean() >= 0.9:
            best, best_d = (depth, far), d
    return best


def _ray_end(mask: np.ndarray, start: np.ndarray, inward: np.ndarray) -> np.ndarray:
    """March from `start` along `inward` in half-pixel steps until the blob is left."""
    h, w = mask.shape
    end = start.copy()
    for _ in range(2 * (h + w)):
        nxt = end + 0.5 * inward
        xi, yi = int(round(nxt[0])), int(round(nxt[1]))
        if not (0 <= xi < w and 0 <= yi < h and mask[yi, xi]):
            break
        end = nxt
    return end


def solidity(mask: np.ndarray) -> float:
    """Pixel area over the pixel area of the filled convex hull: 1 for a convex blob."""
    pts = cv2.findNonZero(mask.view(np.uint8))
    if pts is None:
        return 0.0
    hull = np.zeros(mask.shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(pts), 1)
    return float(np.count_nonzero(mask)) / max(int(np.count_nonzero(hull)), 1)


def _regrow(pieces: list[np.ndarray], mask: np.ndarray) -> list[np.ndarray]:
    """Hand the cut line's pixels (and crumbs) back to the piece they touch."""
    labels = np.zeros(mask.shape, np.uint16)
    for i, piece in enumerate(pieces, 1):
        labels[piece] = i
    k = np.ones((3, 3), np.uint8)
    for _ in range(3):
        grown = cv2.dilate(labels, k)
        fill = mask & (labels == 0) & (grown > 0)
        if not fill.any():
            break
        labels[fill] = grown[fill]
    return [labels == i for i in range(1, len(pieces) + 1)]


def dents_of(mask: np.ndarray, min_depth: float = 0.0) -> list[tuple]:
    """A blob's dents at least `min_depth` px deep, deepest first, as (depth px, deepest point
    (x, y), unit inward direction).

    Inward points from the midpoint of the hull edge that bridges the dent to its deepest point.
    """
    cs, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return []
    c = max(cs, key=len)
    if len(c) < 4:
        return []
    try:
        d = cv2.convexityDefects(c, cv2.convexHull(c, returnPoints=False))
    except cv2.error:  # a self-touching outline
        return []
    if d is None or d.size == 0:
        return []
    d = d.reshape(-1, 4)
    d = d[d[:, 3] >= 256 * min_depth]
    if d.size == 0:
        return []
    d = d[np.argsort(-d[:, 3])]
    pts = c.reshape(-1, 2).astype(np.float64)
    far = pts[d[:, 2]]
    v = far - (pts[d[:, 0]] + pts[d[:, 1]]) / 2
    norm = np.hypot(v[:, 0], v[:, 1])
    ok = norm > 0
    v = v[ok] / norm[ok, None]
    return list(zip((d[ok, 3] / 256.0).tolist(), far[ok], v, strict=True))


def split_necks(mask: np.ndarray, neck: float, min_peak: float,
                step: float = 0.5) -> list[np.ndarray]:
    """Split a blob where it narrows to a neck: distance-transform markers + watershed.

    Rising through the distance map in `step` px levels, the first level t at which the blob
    falls into two or more parts whose peaks reach t / `neck` (and `min_peak`) marks bodies
    joined by a neck at most `neck` times as wide as the thinner of them; a long single body
    breaks only near its own half-width, which fails the test. The markers then flood the blob
    downhill (watershed by immersion) and each piece is split again.
    """
    m = np.zeros((mask.shape[0] + 2, mask.shape[1] + 2), np.uint8)
    m[1:-1, 1:-1] = mask  # a 1-px frame so the transform sees the outside
    dist = cv2.distanceTransform(m, cv2.DIST_L2, 5)
    for t in np.arange(step, float(dist.max()), step):
        n, lab = cv2.connectedComponents((dist > t).view(np.uint8), connectivity=8,
                                         ltype=cv2.CV_32S)
        if n <= 2:
            continue
        peak = np.zeros(n, np.float32)
        np.maximum.at(peak, lab.ravel(), dist.ravel())
        good = [k for k in range(1, n) if peak[k] >= max(t / neck, min_peak)]
        if len(good) < 2:
            continue
        markers = np.zeros(m.shape, np.uint16)
        for i, k in enumerate(good, 1):
            markers[lab == k] = i
        labels = flood(markers, dist, step)[1:-1, 1:-1]
        pieces = [labels == i for i in range(1, len(good) + 1)]
        return [q for p in pieces for q in split_necks(p, neck, min_peak, step)]
    return [mask]


def flood(labels: np.ndarray, dist: np.ndarray, step: float) -> np.ndarray:
    """Watershed by immersion on -dist: grow the labels level by level, highest ground first.

    At each level the labels spread (3x3, repeatedly) over unlabelled pixels at or above it;
    where two meet, the larger id wins: a one-pixel bias no box notices.
    """
    k = np.ones((3, 3), np.uint8)
    for t in np.arange(float(dist.max()), -step, -step):
        allowed = dist >= max(t, 1e-6)
        for _ in range(labels.shape[0] + labels.shape[1]):
            grown = cv2.dilate(labels, k)
            new = allowed & (labels == 0) & (grown > 0)
            if not new.any():
                break
            labels[new] = grown[new]
    return labels
