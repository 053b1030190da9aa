"""Sampling and composing synthetic workspaces: single-part training photos and cluttered scenes.

Everything random comes from the `numpy.random.Generator` passed in, one per image, so a dataset
is a pure function of its seed and settings (and images can be made in any order or in parallel).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from pickplace.data.synth.defaults import look
from pickplace.data.synth.parts import (
    BAND_COLOURS,
    KIND_CLASS,
    LEAD_BGR,
    Part,
    local_grid,
    render_local,
    window,
)

CLASS_IDS = {"CAP": 0, "RES": 1, "OTHER": 2}
OTHER = "OTHER"
# look.classes / look.kinds as the frozen looks hold them: ((class, (kind, ...)), ...) and
# ((kind, share), ...); None: the paper's classes (KIND_CLASS) and its draw by class.
Classes = tuple[tuple[str, tuple[str, ...]], ...] | None
Kinds = tuple[tuple[str, float], ...] | None


def kind_classes(classes: Classes) -> dict[str, str]:
    """kind -> class name: look.classes' lists, every kind they leave out OTHER."""
    if classes is None:
        return dict(KIND_CLASS)
    out = dict.fromkeys(KIND_CLASS, OTHER)
    for name, kinds in classes:
        out.update(dict.fromkeys(kinds, name))
    return out


def class_names(classes: Classes) -> list[str]:
    """The dataset's class names in id order: look.classes' then OTHER (default CAP, RES, OTHER)."""
    return list(CLASS_IDS) if classes is None else [*(c for c, _ in classes), OTHER]


def as_classes(v: Mapping | None) -> Classes:
    """look.classes from its config mapping {class: [kind, ...]} (None stays None)."""
    return None if v is None else tuple(
        (str(c), ks if isinstance(ks, str) else tuple(str(k) for k in ks)) for c, ks in v.items())


def as_kinds(v: Mapping | None) -> Kinds:
    """look.kinds from its config mapping {kind: share} (None stays None)."""
    return None if v is None else tuple((str(k), float(w)) for k, w in v.items())


def check_kinds(classes: Classes, kinds: Kinds) -> None:
    """ValueError naming the first bad entry of look.classes or look.kinds."""
    known = ", ".join(KIND_CLASS)
    seen: dict[str, str] = {}
    for name, ks in classes or ():
        if not name or name == OTHER or not name.replace("_", "").isalnum():
            raise ValueError(f"look.classes: {name!r} is not a class name (letters, digits, _; "
                             "not OTHER: the kinds left out are OTHER)")
        if isinstance(ks, str) or not ks:
            raise ValueError(f"look.classes.{name}: give a list of part kinds ({known})")
        for k in ks:
            if k not in KIND_CLASS:
                raise ValueError(f"look.classes.{name}: {k!r} is not a part kind ({known})")
            if k in seen:
                raise ValueError(f"look.classes: {k} is in both {seen[k]} and {name}")
            seen[k] = name
    if classes is not None and not classes:
        raise ValueError("look.classes: name at least one class (null: CAP, RES and OTHER)")
    for k, w in kinds or ():
        if k not in KIND_CLASS:
            raise ValueError(f"look.kinds: {k!r} is not a part kind ({known})")
        if not w >= 0:
            raise ValueError(f"look.kinds.{k}={w}: a share must be >= 0")
    if kinds is not None and not sum(w for _, w in kinds) > 0:
        raise ValueError("look.kinds: give one kind a share above 0 (null: the usual draw)")


@dataclass(frozen=True)
class Look:
    """How parts and photos look: sizes in cm and the photo's degradations. Each default is
    configs/look/paper.yaml's, which says what it does."""

    px_per_cm: float  # the caller's: synth.yaml's px_per_cm for the paper look
    size_spread: float = look("paper", "size_spread")  # each part scaled by U(1 - s, 1 + s)
    lead_len_cm: tuple[float, float] = look("paper", "lead_len_cm")
    lead_w_cm: float = look("paper", "lead_w_cm")
    blue_resistor_share: float = look("paper", "blue_resistor_share")
    shadow: float = look("paper", "shadow")  # darkening under a part, 0 = none
    lighting: float = look("paper", "lighting")  # the lighting gradient's strength
    noise: tuple[float, float] = look("paper", "noise")  # sensor noise sigma, grey levels
    blur: tuple[float, float] = look("paper", "blur")  # Gaussian blur sigma, px
    jpeg_quality: tuple[int, int] = look("paper", "jpeg_quality")
    tilt_deg: float = look("paper", "tilt_deg")  # scenes: camera tilt up to this (sheet.py)
    classes: Classes = look("paper", "classes")  # which kinds are which class
    kinds: Kinds = look("paper", "kinds")  # every part drawn from these kinds by share


def _jitter(rng: np.random.Generator, bgr, amount: float = 18.0) -> np.ndarray:
    return np.clip(np.asarray(bgr, np.float32) + rng.uniform(-amount, amount, 3), 0, 255)


CAP_KINDS = (0.5, 0.2, 0.3)  # electrolytic lying, electrolytic standing, ceramic disc


def pick_kind(rng: np.random.Generator, label: str, kinds: Kinds = None,
              cap_kinds: tuple = CAP_KINDS) -> str:
    """Which kind a part of class `label` (CAP, RES or OTHER) is; `kinds`: drawn by its shares
    instead, whatever the label."""
    if kinds is not None:
        w = np.array([s for _, s in kinds], np.float64)
        return str(kinds[int(rng.choice(len(kinds), p=w / w.sum()))][0])
    if label == "RES":
        return "resistor"
    if label == "CAP":
        return str(rng.choice(["electrolytic_lying", "electrolytic_standing", "ceramic"],
                              p=list(cap_kinds)))
    if label == OTHER:
        return str(rng.choice(["transistor", "diode"]))
    raise ValueError(f"unknown label {label!r}")


def sample_part(
    rng: np.random.Generator, label: str, look: Look, cap_kinds: tuple = CAP_KINDS
) -> Part:
    """A random part of class `label` (CAP, RES or OTHER; any class with look.kinds) at the
    origin, sizes in px."""
    s = look.px_per_cm * rng.uniform(1 - look.size_spread, 1 + look.size_spread)
    u = rng.uniform
    kind = pick_kind(rng, label, look.kinds, cap_kinds)
    if kind == "resistor":
        length, width = u(0.6, 0.95) * s, u(0.22, 0.32) * s
        blue = rng.random() < look.blue_resistor_share
        body = _jitter(rng, (175, 120, 55) if blue else (140, 188, 215))
        digits = rng.integers(0, 10, size=3 + int(blue))  # 4 bands beige, 5 bands blue (1 %)
        tol = 1 if blue else 10  # brown 1 % or gold 5 %
        bands = [_jitter(rng, BAND_COLOURS[k], 8) for k in [*digits, tol]]
        colours = np.vstack([body, *bands])
    elif kind == "ceramic":
        d = u(0.4, 0.75) * s
        length, width = d, d * u(0.8, 0.95)
        body = (40, 120, 215) if rng.random() < 0.6 else (45, 85, 150)
        colours = np.vstack([_jitter(rng, body)])
    elif kind.startswith("electrolytic"):
        d = u(0.45, 0.7) * s
        length, width = (u(0.65, 1.1) * s, d) if kind == "electrolytic_lying" else (d, d)
        sleeve = [(70, 35, 20), (35, 35, 35), (90, 50, 25)][rng.integers(3)]
        colours = np.vstack(
            [
                _jitter(rng, sleeve, 10),
                _jitter(rng, (200, 196, 188), 10),
                _jitter(rng, (170, 170, 175), 10),
            ]
        )
    elif kind == "transistor":
        length, width = u(0.4, 0.5) * s, u(0.35, 0.45) * s
        colours = np.vstack([_jitter(rng, (32, 32, 32), 6)])
    else:  # diode
        length, width = u(0.35, 0.55) * s, u(0.16, 0.24) * s
        glass = rng.random() < 0.4
        colours = np.vstack(
            [
                _jitter(rng, (70, 140, 200) if glass else (30, 30, 30), 8),
                _jitter(rng, (30, 30, 30) if glass else (190, 190, 190), 8),
            ]
        )
    return Part(
        kind=str(kind),
        cx=0.0,
        cy=0.0,
        angle=float(u(0, np.pi)),
        length=float(length),
        width=float(width),
        lead_len=float(u(*look.lead_len_cm) * look.px_per_cm),
        lead_w=float(look.lead_w_cm * look.px_per_cm),
        colours=colours.astype(np.float32),
        lead_bend=float(u(-0.08, 0.08)),
    )


def body_radius(p: Part) -> float:
    """Half the body's diagonal: a circle that holds the body at any angle."""
    return 0.5 * float(np.hypot(p.length, p.width))


def background(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """A white sheet with faint low-frequency texture, float32 BGR."""
    base = _jitter(rng, (244, 245, 242), 4)
    tex = rng.normal(0, 1, (max(height // 24, 2), max(width // 24, 2))).astype(np.float32)
    tex = cv2.resize(tex, (width, height), interpolation=cv2.INTER_CUBIC)
    img = np.empty((height, width, 3), np.float32)
    img[:] = base
    return img + 2.0 * tex[..., None]


def compose(rng: np.random.Generator, parts: list[Part], height: int, width: int, look: Look):
    """Draw `parts` (already placed) on a sheet; return (uint8 BGR image, body boxes)."""
    img, boxes = draw(rng, parts, height, width, look)
    return degrade(rng, img, look), boxes


def draw(rng: np.random.Generator, parts: list[Part], height: int, width: int, look: Look,
         paint: Callable[[np.ndarray], None] | None = None) -> tuple[np.ndarray, list[list[int]]]:
    """The sheet with `parts` on it before the camera's degradations -> (float32 BGR, boxes).

    `paint` prints on the bare sheet, under the parts and their shadows (the markers).
    """
    img = background(rng, height, width)
    if paint is not None:
        paint(img)
    shadow = np.zeros((height, width), np.float32)
    drawn = []
    for p in parts:
        win = window(p, height, width)
        if win is None:
            raise ValueError("a part lies outside the image")
        u, v = local_grid(p, *win)
        sd, bgr, lead_sd = render_local(p, u, v)
        a_body = np.clip(0.5 - sd, 0, 1)
        a_lead = np.clip(0.5 - lead_sd, 0, 1)
        shadow[win] = np.maximum(shadow[win], np.maximum(a_body, a_lead))
        drawn.append((win, a_body, bgr, a_lead))
    # Soft shadows: one light for the whole frame, cast down-right of every part.
    ang = rng.uniform(0, 2 * np.pi)
    off = rng.uniform(1.5, 3.5)
    m = np.float32([[1, 0, off * np.cos(ang)], [0, 1, off * np.sin(ang)]])
    shadow = cv2.warpAffine(shadow, m, (width, height))
    shadow = cv2.GaussianBlur(shadow, (0, 0), 2.5)
    img *= (1 - look.shadow * shadow)[..., None]
    boxes = []
    for win, a_body, bgr, a_lead in drawn:
        tile = img[win]
        tile += (LEAD_BGR - tile) * a_lead[..., None]
        tile += (bgr - tile) * a_body[..., None]
        ys, xs = np.nonzero(a_body >= 0.5)
        x0, y0 = win[1].start + xs.min(), win[0].start + ys.min()
        boxes.append([int(x0), int(y0), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)])
    return img, boxes


def degrade(rng: np.random.Generator, img: np.ndarray, look: Look) -> np.ndarray:
    """Lighting gradient, slight blur, sensor noise, JPEG-ready uint8."""
    h, w = img.shape[:2]
    ang = rng.uniform(0, 2 * np.pi)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    ramp = (xx / w - 0.5) * np.cos(ang) + (yy / h - 0.5) * np.sin(ang)
    img *= (1 - look.lighting * rng.uniform(0.3, 1.0) * ramp)[..., None]
    img = cv2.GaussianBlur(img, (0, 0), rng.uniform(*look.blur))
    img += rng.normal(0, rng.uniform(*look.noise), img.shape).astype(np.float32)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def place_single(rng: np.random.Generator, p: Part, height: int, width: int) -> str:
    """Put one part at the centre or in a corner of a training photo, as the paper's 312 photos."""
    spot = str(rng.choice(["centre", "top-left", "top-right", "bottom-left", "bottom-right"]))
    r = body_radius(p) + 2
    fx = {"centre": 0.5, "top-left": 0.0, "bottom-left": 0.0}.get(spot, 1.0)
    fy = {"centre": 0.5, "top-left": 0.0, "top-right": 0.0}.get(spot, 1.0)
    span_x, span_y = max(width - 2 * r, 0), max(height - 2 * r, 0)
    jx, jy = rng.uniform(-0.12, 0.12, 2) if spot == "centre" else rng.uniform(0, 0.15, 2)
    p.cx = r + span_x * float(np.clip(fx + (jx if fx < 1 else -jx), 0, 1))
    p.cy = r + span_y * float(np.clip(fy + (jy if fy < 1 else -jy), 0, 1))
    return spot


def keepout_area(parts: list[Part], gap_px: float) -> float:
    """Area (px^2) of the discs that keep the parts' bodies `gap_px` apart: what scattering uses."""
    return float(sum(np.pi * (body_radius(p) + 0.5 * gap_px) ** 2 for p in parts))


def place_scene(
    rng: np.random.Generator,
    parts: list[Part],
    height: int,
    width: int,
    touch_share: float,
    gap_px: float,
    tries: int = 400,
    touch_range: tuple[float, float] = (0.8, 1.0),
    keepout: Sequence[tuple[float, float, float, float]] = (),
) -> list[bool] | None:
    """Scatter parts so bodies stay apart, except a `touch_share` placed against a neighbour.

    Returns, per part, whether it touches or overlaps another body. A part meant to touch that
    finds no spot against any neighbour in `tries` draws (beside a touching pair there is often
    none) lies free instead; `None` when a part finds no free spot either, and the caller draws a
    fresh layout. Leads may cross anything, as they do on a real bench, except the `keepout`
    rectangles (x0, y0, x1, y1): nothing of a part, leads included, lies in them (the markers).
    """
    touching = [False] * len(parts)
    # Centres and radii of the parts placed so far, so one draw is checked against all at once.
    xs, ys, rs = (np.empty(len(parts)) for _ in range(3))
    placed: list[int] = []
    for i, p in enumerate(parts):
        r = body_radius(p)
        want_touch = bool(placed) and rng.random() < touch_share
        for k in range(2 * tries if want_touch else tries):
            partner = None
            if want_touch and k < tries:
                partner = int(rng.choice(placed))
                q = parts[partner]
                # Mean radii times touch_range, so elongated bodies touch or overlap (a low
                # factor piles one on another).
                d = (0.25 * (p.length + p.width) + 0.25 * (q.length + q.width)) * rng.uniform(
                    *touch_range
                )
                a = rng.uniform(0, 2 * np.pi)
                p.cx, p.cy = q.cx + d * np.cos(a), q.cy + d * np.sin(a)
            else:
                p.cx, p.cy = rng.uniform(r + 1, width - r - 1), rng.uniform(r + 1, height - r - 1)
            if not (r + 1 <= p.cx <= width - r - 1 and r + 1 <= p.cy <= height - r - 1):
                continue
            if keepout and _in_keepout(p, r + p.lead_len, keepout):
                continue
            clear = np.hypot(p.cx - xs[:i], p.cy - ys[:i]) > r + rs[:i] + gap_px
            if partner is not None:
                clear[partner] = True
            if clear.all():
                break
        else:
            return None
        if partner is not None:
            touching[i] = touching[partner] = True
        xs[i], ys[i], rs[i] = p.cx, p.cy, r
        placed.append(i)
    return touching


def _in_keepout(p: Part, reach: float, keepout) -> bool:
    """Whether the disc of radius `reach` around the part's centre meets a keep-out rectangle."""
    for x0, y0, x1, y1 in keepout:
        dx, dy = max(x0 - p.cx, 0.0, p.cx - x1), max(y0 - p.cy, 0.0, p.cy - y1)
        if dx * dx + dy * dy < reach * reach:
            return True
    return False
