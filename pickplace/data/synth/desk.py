"""What lies around the parts in look=tray: a desk, a translucent tray with its rim, and a hand.

The desk and the tray are drawn on the table plane (plane px, see camera.py) and then seen through
the camera's homography in one warp; the fingers are drawn in the image, above everything, since
they are nearer the camera than the table and the tilt barely changes their look.
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np


class Tray(NamedTuple):
    """The tray's floor (where parts lie) as a plane rectangle, plane px."""

    x0: float
    y0: float
    x1: float
    y1: float


def _noise(rng: np.random.Generator, h: int, w: int, cell: int) -> np.ndarray:
    """Smooth noise of unit spread at a feature size of about `cell` px."""
    small = rng.standard_normal((max(h // cell, 2), max(w // cell, 2)), dtype=np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)


def desk(rng: np.random.Generator, h: int, w: int, wood_share: float) -> np.ndarray:
    """A dark desk (grey to blue-black) or, with `wood_share`, a wooden one; float32 BGR."""
    img = np.empty((h, w, 3), np.float32)
    if rng.random() < wood_share:
        img[:] = np.array((55, 95, 140), np.float32) * rng.uniform(0.5, 1.1)
        ang = rng.uniform(0, np.pi)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        along = xx * np.cos(ang) + yy * np.sin(ang)
        warp = 25 * _noise(rng, h, w, 160)
        grain = np.sin((along + warp) / rng.uniform(3, 8)) * 0.5 + 0.5
        img *= (0.8 + 0.3 * grain)[..., None]
    else:
        img[:] = rng.uniform(25, 75) + rng.uniform(-6, 6, 3)
    img += (6 * _noise(rng, h, w, 48) + 2 * _noise(rng, h, w, 3))[..., None]
    return img


def _rounded_poly(x0, y0, x1, y1, r: float) -> np.ndarray:
    """A rounded rectangle's outline (plane px) as cv2 points with 4 fractional bits."""
    r = max(min(r, (x1 - x0) / 2, (y1 - y0) / 2), 1)
    pts = []
    for cx, cy, a0 in ((x1 - r, y0 + r, -90), (x1 - r, y1 - r, 0), (x0 + r, y1 - r, 90),
                       (x0 + r, y0 + r, 180)):
        for a in np.radians(np.linspace(a0, a0 + 90, 8)):
            pts.append((cx + r * np.cos(a), cy + r * np.sin(a)))
    return np.round(np.array(pts) * 16).astype(np.int32)


def _rounded_rect(mask: np.ndarray, x0, y0, x1, y1, r: float, value: float) -> None:
    """Fill a rounded rectangle (plane px) on `mask` with `value`, anti-aliased."""
    cv2.fillPoly(mask, [_rounded_poly(x0, y0, x1, y1, r)], value, cv2.LINE_AA, shift=4)


def tray(rng: np.random.Generator, img: np.ndarray, look, scale: float, centre) -> Tray:
    """Draw the tray on the plane image `img` (in place) and return its floor rectangle.

    The tray's width is drawn in cm from `look.tray_cm`, its height 0.6-0.72 of it (the real
    tray's proportions), its centre off the view's `centre` (plane-image px) by up to a fifth of
    the frame, so part of the frame is desk; the rim is a band of `look.tray_rim_cm` with glints.
    """
    h, w = img.shape[:2]
    tw = rng.uniform(*look.tray_cm) * scale
    th = tw * rng.uniform(0.6, 0.72)
    cx = centre[0] + rng.uniform(-0.2, 0.2) * w
    cy = centre[1] + rng.uniform(-0.12, 0.12) * h
    x0, y0, x1, y1 = cx - tw / 2, cy - th / 2, cx + tw / 2, cy + th / 2
    rim = rng.uniform(*look.tray_rim_cm) * scale
    # The plastic lets the desk through a little: a light floor over it, slightly tinted.
    floor = np.array((236, 238, 234), np.float32) * rng.uniform(0.9, 1.05) + rng.uniform(-8, 8, 3)
    opacity = rng.uniform(0.8, 0.95)
    m_out = np.zeros((h, w), np.float32)
    _rounded_rect(m_out, x0, y0, x1, y1, 0.6 * scale, 1.0)
    m_in = np.zeros((h, w), np.float32)
    _rounded_rect(m_in, x0 + rim, y0 + rim, x1 - rim, y1 - rim, 0.5 * scale, 1.0)
    rim_only = np.clip(m_out - m_in, 0, 1)
    shade = 1 + 0.05 * _noise(rng, h, w, 90)
    top = floor * shade[..., None]
    img *= (1 - opacity * m_out)[..., None]
    img += (opacity * m_out)[..., None] * top
    # The rim: a little darker where the wall slopes, bright glints along its edges.
    img *= (1 - rng.uniform(0.05, 0.2) * rim_only)[..., None]
    glint = np.zeros((h, w), np.float32)
    for _ in range(int(rng.integers(2, 5))):
        t = rng.uniform(0.1, 0.9) * rim
        _outline(glint, x0 + t, y0 + t, x1 - t, y1 - t, 0.6 * scale, rng.uniform(0.3, 1))
    edge = np.zeros((h, w), np.float32)
    _outline(edge, x0 + rim, y0 + rim, x1 - rim, y1 - rim, 0.5 * scale, 1.0)
    _outline(edge, x0, y0, x1, y1, 0.6 * scale, 1.0)
    img += (cv2.GaussianBlur(glint, (0, 0), 0.8) * rng.uniform(20, 45))[..., None]
    img -= (cv2.GaussianBlur(edge, (0, 0), 0.7) * rng.uniform(30, 70))[..., None]
    fx0, fy0, fx1, fy1 = x0 + rim, y0 + rim, x1 - rim, y1 - rim
    _scratches(rng, img, (fx0, fy0, fx1, fy1), look, scale)
    _reflections(rng, img, (fx0, fy0, fx1, fy1), look)
    return Tray(fx0, fy0, fx1, fy1)


def _outline(mask: np.ndarray, x0, y0, x1, y1, r: float, value: float) -> None:
    """A 1 px anti-aliased outline of a rounded rectangle."""
    cv2.polylines(mask, [_rounded_poly(x0, y0, x1, y1, r)], True, value, 1, cv2.LINE_AA, shift=4)


def _scratches(rng: np.random.Generator, img: np.ndarray, floor, look, scale: float) -> None:
    """Thin straight or gently bent lines on the floor, lighter or darker: they look like leads."""
    x0, y0, x1, y1 = floor
    mask = np.zeros(img.shape[:2], np.float32)
    for _ in range(int(rng.integers(look.scratches[0], look.scratches[1] + 1))):
        n = rng.uniform(1, 8) * scale
        a = rng.uniform(0, np.pi)
        px, py = rng.uniform(x0, x1), rng.uniform(y0, y1)
        bend = rng.uniform(-0.3, 0.3)
        t = np.linspace(-0.5, 0.5, 6)
        xs = px + n * t * np.cos(a) - bend * n * (t**2 - 0.25) * np.sin(a)
        ys = py + n * t * np.sin(a) + bend * n * (t**2 - 0.25) * np.cos(a)
        pts = np.round(np.stack([xs, ys], 1) * 16).astype(np.int32)
        cv2.polylines(mask, [pts], False, rng.uniform(-1, 1), 1, cv2.LINE_AA, shift=4)
    inside = np.zeros_like(mask)
    _rounded_rect(inside, x0, y0, x1, y1, 0.5 * scale, 1.0)
    img += (mask * inside * rng.uniform(10, 28))[..., None]


def _reflections(rng: np.random.Generator, img: np.ndarray, floor, look) -> None:
    """Soft elongated glare from the room's lights on the plastic."""
    x0, y0, x1, y1 = floor
    h, w = img.shape[:2]
    glare = np.zeros((h, w), np.float32)
    for _ in range(int(rng.integers(look.reflections[0], look.reflections[1] + 1))):
        c = (int(rng.uniform(x0, x1)), int(rng.uniform(y0, y1)))
        ax = (int(rng.uniform(0.05, 0.3) * (x1 - x0)), int(rng.uniform(0.02, 0.08) * (y1 - y0)))
        cv2.ellipse(glare, c, ax, rng.uniform(0, 180), 0, 360, rng.uniform(0.3, 1.0), -1)
    if glare.any():
        # Blurred at 1/8 size: the glare is smooth, and a full-size blur this wide costs 10x.
        small = cv2.resize(glare, (max(w // 8, 1), max(h // 8, 1)), interpolation=cv2.INTER_AREA)
        small = cv2.GaussianBlur(small, (0, 0), 0.005 * (x1 - x0))
        glare = cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)
        img += (255 - img) * (0.35 * glare)[..., None]


def desk_clutter(rng: np.random.Generator, img: np.ndarray, floor: Tray, scale: float) -> None:
    """A dark object on the desk beside the tray (a stand, a tool), drawn on the plane."""
    h, w = img.shape[:2]
    side = rng.choice(["left", "right"]) if floor.x0 > 0.2 * w or floor.x1 < 0.8 * w else None
    if side is None:
        return
    r = rng.uniform(4, 9) * scale
    cx = floor.x0 - r * rng.uniform(0.9, 1.3) if side == "left" else floor.x1 + r * rng.uniform(
        0.9, 1.3
    )
    cy = rng.uniform(0.2, 0.8) * h
    mask = np.zeros((h, w), np.float32)
    cv2.circle(mask, (int(cx), int(cy)), int(r), 1.0, -1, cv2.LINE_AA)
    rings = np.zeros_like(mask)
    for k in range(1, 4):
        cv2.circle(rings, (int(cx), int(cy)), int(r * k / 4.2), 1.0, 2, cv2.LINE_AA)
    colour = rng.uniform(18, 45)
    img *= (1 - mask)[..., None]
    img += (mask * (colour + 12 * cv2.GaussianBlur(rings, (0, 0), 2)))[..., None]


class Finger(NamedTuple):
    """A fingertip entering the frame: a capsule from (x0, y0) outside to (x1, y1), radius r."""

    x0: float
    y0: float
    x1: float
    y1: float
    r: float


def fingers(rng: np.random.Generator, size: tuple[int, int], look, scale: float,
            avoid: list[list[int]]) -> list[Finger]:
    """0 or more fingertips at one edge of the frame (a hand holding the tray), clear of `avoid`
    (body boxes [x, y, w, h], image px), so no labelled body is hidden."""
    if rng.random() >= look.hand_share:
        return []
    w, h = size
    edge = rng.integers(4)
    out: list[Finger] = []
    for _ in range(int(rng.integers(look.fingers[0], look.fingers[1] + 1))):
        r = rng.uniform(0.7, 1.0) * scale
        depth = rng.uniform(0.5, 3.0) * scale
        t = rng.uniform(0.05, 0.95)
        tilt = rng.uniform(-0.4, 0.4)
        if edge in (0, 1):  # left or right
            x_in = depth if edge == 0 else w - depth
            x_out = -2 * r if edge == 0 else w + 2 * r
            y = t * h
            f = Finger(x_out, y - tilt * 2 * r, x_in, y, r)
        else:  # top or bottom
            y_in = depth if edge == 2 else h - depth
            y_out = -2 * r if edge == 2 else h + 2 * r
            x = t * w
            f = Finger(x - tilt * 2 * r, y_out, x, y_in, r)
        if not any(_near(f, b) for b in avoid):
            out.append(f)
    return out


def _near(f: Finger, box: list[int]) -> bool:
    """Whether a finger's capsule comes within its radius of a box (a coarse, safe test)."""
    x, y, bw, bh = box
    qx, qy = np.clip(f.x1, x, x + bw), np.clip(f.y1, y, y + bh)
    seg = np.array([f.x1 - f.x0, f.y1 - f.y0])
    t = np.clip(np.dot([qx - f.x0, qy - f.y0], seg) / max(seg @ seg, 1e-9), 0, 1)
    d = np.hypot(f.x0 + t * seg[0] - qx, f.y0 + t * seg[1] - qy)
    return bool(d < f.r + 0.5 * max(bw, bh) + 4)


def draw_fingers(rng: np.random.Generator, img: np.ndarray, found: list[Finger]) -> None:
    """Skin over the image (in place): shaded across the finger, a lighter nail at the tip."""
    h, w = img.shape[:2]
    for f in found:
        skin = np.array((105, 140, 195), np.float32) * rng.uniform(0.7, 1.15) + rng.uniform(
            -10, 10, 3
        )
        xs = slice(max(int(min(f.x0, f.x1) - f.r - 2), 0), min(int(max(f.x0, f.x1) + f.r + 2), w))
        ys = slice(max(int(min(f.y0, f.y1) - f.r - 2), 0), min(int(max(f.y0, f.y1) + f.r + 2), h))
        if xs.start >= xs.stop or ys.start >= ys.stop:
            continue
        y, x = np.mgrid[ys, xs].astype(np.float32)
        seg = np.array([f.x1 - f.x0, f.y1 - f.y0], np.float32)
        t = np.clip(((x - f.x0) * seg[0] + (y - f.y0) * seg[1]) / float(seg @ seg), 0, 1)
        d = np.hypot(x - f.x0 - t * seg[0], y - f.y0 - t * seg[1])
        alpha = np.clip(f.r - d + 0.5, 0, 1)
        across = np.clip(d / f.r, 0, 1)
        col = skin * (0.65 + 0.4 * np.sqrt(1 - across**2))[..., None]
        nail = np.hypot(x - f.x1 + 0.35 * f.r * seg[0] / np.linalg.norm(seg),
                        y - f.y1 + 0.35 * f.r * seg[1] / np.linalg.norm(seg)) < 0.5 * f.r
        col[nail] = col[nail] * 0.6 + np.float32(0.4 * 235)
        tile = img[ys, xs]
        tile += (col - tile) * alpha[..., None]
