"""Analytic renderers for electronic parts seen from above.

Each part is a signed-distance body plus thin leads, evaluated on the pixel grid around it, so edges
are anti-aliased exactly and a part can sit at any sub-pixel position and angle. Coordinates are
continuous pixels with pixel `i` covering `[i, i+1)`, so a body box `[xmin, ymin, w, h]` has its
centre at `xmin + w/2`, the paper's eq. 10-11.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Resistor colour code (BGR). Digits 0-9, then gold and silver tolerance bands.
BAND_COLOURS = np.array(
    [
        (20, 20, 20),
        (20, 50, 110),
        (30, 30, 200),
        (20, 110, 240),
        (40, 220, 240),
        (50, 150, 40),
        (200, 90, 30),
        (150, 50, 130),
        (130, 130, 130),
        (240, 240, 240),
        (50, 160, 200),
        (190, 190, 190),
    ],
    dtype=np.float32,
)
LEAD_BGR = np.array((178, 178, 184), np.float32)

# Which class each kind belongs to by default (scene.py kind_classes; look.classes names others);
# the class names are the dataset's contract (CAP=0, RES=1).
KIND_CLASS = {
    "resistor": "RES",
    "electrolytic_lying": "CAP",
    "electrolytic_standing": "CAP",
    "ceramic": "CAP",
    "transistor": "OTHER",
    "diode": "OTHER",
}


@dataclass
class Part:
    """One part to draw: where, how big (px) and how it looks."""

    kind: str
    cx: float
    cy: float
    angle: float  # radians, the body's long axis against +x
    length: float  # body length along its axis, px
    width: float  # body width across, px
    lead_len: float  # px beyond the body
    lead_w: float  # px
    colours: np.ndarray  # (k, 3) BGR: body colour first, then bands/stripe
    lead_bend: float = 0.0  # radians, leads splay a little as real ones do
    # look=tray only (the paper's look draws straight leads of one length): per lead, a bend
    # (radians) part-way along, where it kinks, and a length factor, as leads bent by handling.
    lead_kinks: tuple[float, ...] = ()
    lead_kink_at: float = 0.5
    lead_scales: tuple[float, ...] = ()
    print_seed: int = -1  # look=tray: a can's printed text and gloss from this seed; -1: none

    def extent(self) -> float:
        """Radius around the centre that holds every drawn pixel, shadow included."""
        return 0.5 * np.hypot(self.length, self.width) + self.lead_len + 2 * self.lead_w + 4


def _sd_box(u: np.ndarray, v: np.ndarray, a: float, b: float, r: float) -> np.ndarray:
    """Signed distance to a rounded rectangle of half-sizes a x b and corner radius r."""
    r = min(r, a, b)
    qx = np.abs(u) - (a - r)
    qy = np.abs(v) - (b - r)
    outside = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0))
    return outside + np.minimum(np.maximum(qx, qy), 0) - r


def _sd_segment(u, v, u0, v0, u1, v1) -> np.ndarray:
    """Distance to the segment (u0, v0)-(u1, v1)."""
    du, dv = u1 - u0, v1 - v0
    t = np.clip(((u - u0) * du + (v - v0) * dv) / (du * du + dv * dv + 1e-12), 0, 1)
    return np.hypot(u - u0 - t * du, v - v0 - t * dv)


def _cylinder_shade(v: np.ndarray, b: float) -> np.ndarray:
    """Lambert-like shading across a lying cylinder, with a soft highlight off the axis."""
    n = np.clip(v / max(b, 1e-6), -1, 1)
    return 0.55 + 0.45 * np.sqrt(1 - n * n) + 0.35 * np.exp(-(((n + 0.35) / 0.18) ** 2))


def _leads(p: Part, u, v, ends: list[tuple[float, float, float]]) -> np.ndarray:
    """Distance field of straight leads starting at (u, v) with direction angle (local frame)."""
    d = np.full(u.shape, np.inf, np.float32)
    for u0, v0, ang in ends:
        u1 = u0 + p.lead_len * np.cos(ang)
        v1 = v0 + p.lead_len * np.sin(ang)
        d = np.minimum(d, _sd_segment(u, v, u0, v0, u1, v1))
    return d - p.lead_w / 2


def lead_ends(p: Part) -> list[tuple[float, float, float]]:
    """Where each lead leaves the body, in the part's frame: (u, v, direction angle)."""
    a, b, bend = p.length / 2, p.width / 2, p.lead_bend
    if p.kind in ("resistor", "diode"):  # axial: one out of each end
        return [(-a + 1, 0, np.pi + bend), (a - 1, 0, -bend)]
    if p.kind == "electrolytic_lying":  # radial: both out of one end
        gap = 0.45 * b
        return [(-a + 1, -gap, np.pi + bend), (-a + 1, gap, np.pi - bend)]
    if p.kind == "ceramic":  # both out of one side of the disc
        gap = 0.35 * b
        return [(-0.8 * a, -gap, np.pi + bend), (-0.8 * a, gap, np.pi - bend)]
    if p.kind == "transistor":  # three out of the flat side
        return [(-a + 1, g * b * 0.6, np.pi + g * bend) for g in (-1, 0, 1)]
    return []  # a standing can hides its leads underneath


def render_local(p: Part, u: np.ndarray, v: np.ndarray):
    """Evaluate a part in its local frame: (body_sd, body_bgr, lead_sd), all in px."""
    a, b = p.length / 2, p.width / 2
    c = p.colours
    bgr = np.empty(u.shape + (3,), np.float32)
    bgr[:] = c[0]
    if p.kind in ("resistor", "diode"):
        # Axial: a dog-bone body (end caps slightly wider), leads out of both ends.
        if p.kind == "resistor":
            core = _sd_box(u, v, a * 0.72, b * 0.82, b * 0.4)
            caps = _sd_box(np.abs(u) - a * 0.78, v, a * 0.22, b, b * 0.6)
            sd = np.minimum(core, caps)
            nb = len(c) - 1  # bands: digits spread from one end, tolerance band at the other
            pos = list(np.linspace(-0.62, 0.12, nb - 1)) + [0.58]
            for k, t in enumerate(pos):
                band = np.abs(u - t * a) < a * 0.075
                bgr[band] = c[k + 1]
        else:
            sd = _sd_box(u, v, a, b, b * 0.3)
            bgr[np.abs(u - 0.65 * a) < 0.12 * a] = c[1]
        bgr *= _cylinder_shade(v, b)[..., None]
        leads = _leads(p, u, v, lead_ends(p))
    elif p.kind == "electrolytic_lying":
        # Radial can lying on its side: leads leave one end, polarity stripe along one edge.
        sd = _sd_box(u, v, a, b, b * 0.35)
        stripe = (v > 0.35 * b) & (v < 0.8 * b) & (np.abs(u) < 0.9 * a)
        bgr[stripe] = c[1]
        bgr[(u > 0.82 * a)] = c[2]  # the rubber/aluminium end
        bgr *= _cylinder_shade(v, b)[..., None]
        leads = _leads(p, u, v, lead_ends(p))
    elif p.kind == "electrolytic_standing":
        # Can standing up: a silver top with a vent cross, ringed by the dark sleeve and its stripe.
        r = np.hypot(u, v)
        sd = r - b
        ang = np.arctan2(v, u)
        ring = r > 0.78 * b
        bgr[ring & (np.abs(ang) < 0.6)] = c[1]
        top = r <= 0.78 * b
        bgr[top] = c[2]
        vent = top & ((np.abs(u) < 0.06 * b) | (np.abs(v) < 0.06 * b))
        bgr[vent] = c[2] * 0.6
        bgr *= (0.85 + 0.25 * np.exp(-((r / b - 0.35) ** 2) / 0.1))[..., None]
        leads = np.full(u.shape, np.inf, np.float32)  # hidden underneath
    elif p.kind == "ceramic":
        # Disc capacitor lying flat: a slightly oval disc, both leads out of one side.
        sd = np.hypot(u / a, v / b) * min(a, b) - min(a, b)
        rr = np.hypot(u / a, v / b)
        bgr *= (0.8 + 0.3 * (1 - rr.clip(0, 1)) ** 0.5)[..., None]
        leads = _leads(p, u, v, lead_ends(p))
    elif p.kind == "transistor":
        # TO-92 lying flat: a D-shaped black body, three leads out of the flat side.
        sd = np.maximum(_sd_box(u, v, a, b, b * 0.9), -(u + a * 0.95))
        bgr *= (0.85 + 0.3 * np.exp(-((v / b) ** 2) * 4))[..., None]
        leads = _leads(p, u, v, lead_ends(p))
    else:
        raise ValueError(f"unknown part kind {p.kind!r}")
    return sd, bgr, leads


def window(p: Part, height: int, width: int) -> tuple[slice, slice] | None:
    """The image window that holds the part, or None when it lies wholly outside."""
    e = p.extent()
    x0, x1 = max(int(np.floor(p.cx - e)), 0), min(int(np.ceil(p.cx + e)), width)
    y0, y1 = max(int(np.floor(p.cy - e)), 0), min(int(np.ceil(p.cy + e)), height)
    if x0 >= x1 or y0 >= y1:
        return None
    return slice(y0, y1), slice(x0, x1)


def local_grid(p: Part, ys: slice, xs: slice) -> tuple[np.ndarray, np.ndarray]:
    """Pixel centres of a window in the part's frame (u along its axis, v across)."""
    y, x = np.mgrid[ys, xs].astype(np.float32)
    dx, dy = x + 0.5 - p.cx, y + 0.5 - p.cy
    ca, sa = np.cos(p.angle), np.sin(p.angle)
    return dx * ca + dy * sa, -dx * sa + dy * ca
