"""look=tray: a phone's view of parts in a translucent tray on a desk, randomised (Tobin 2017).

Every frame draws its own scale, camera tilt, desk, tray, light, hand and camera defects, so a
model trained on many such frames has seen a spread of looks that, it is hoped, holds the real
desk as one more sample. Everything random comes from the frame's own generator: a frame is a
pure function of its seed and the settings, as in the paper's look.

Geometry is exact under tilt: parts are placed on the table plane (cm), their bodies drawn by
mapping image pixels back onto the plane, and each body box is the box of its drawn pixels; the
record keeps the plane centre in cm, its image position, and the homography between the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pickplace.data.synth import camera, desk, markers
from pickplace.data.synth.defaults import look
from pickplace.data.synth.markers import QUIET_CM, Markers
from pickplace.data.synth.parts import LEAD_BGR, Part, lead_ends, render_local
from pickplace.data.synth.scene import (
    Classes,
    Kinds,
    Look,
    body_radius,
    check_kinds,
    class_names,
    kind_classes,
    place_scene,
    sample_part,
)


@dataclass(frozen=True)
class TrayLook:
    """Settings of look=tray; each default is configs/look/tray.yaml's, which says what each
    one does."""

    name: str = "tray"
    px_per_cm: float = look("tray", "px_per_cm")
    image_px: tuple[int, int] = look("tray", "image_px")
    scale_px_per_cm: tuple[float, float] = look("tray", "scale_px_per_cm")
    tilt_deg: float = look("tray", "tilt_deg")
    size_spread: float = look("tray", "size_spread")
    lead_len_cm: tuple[float, float] = look("tray", "lead_len_cm")
    lead_w_cm: float = look("tray", "lead_w_cm")
    lead_kink_deg: float = look("tray", "lead_kink_deg")
    blue_resistor_share: float = look("tray", "blue_resistor_share")
    resistor_saturation: tuple[float, float] = look("tray", "resistor_saturation")
    cap_kinds: tuple[float, float, float] = look("tray", "cap_kinds")
    train_objects: tuple[int, int] = look("tray", "train_objects")
    pile_depth: tuple[float, float] = look("tray", "pile_depth")
    desk_wood_share: float = look("tray", "desk_wood_share")
    desk_clutter_share: float = look("tray", "desk_clutter_share")
    tray_cm: tuple[float, float] = look("tray", "tray_cm")
    tray_rim_cm: tuple[float, float] = look("tray", "tray_rim_cm")
    scratches: tuple[int, int] = look("tray", "scratches")
    reflections: tuple[int, int] = look("tray", "reflections")
    hand_share: float = look("tray", "hand_share")
    fingers: tuple[int, int] = look("tray", "fingers")
    shadow: tuple[float, float] = look("tray", "shadow")
    shadow_offset_px: tuple[float, float] = look("tray", "shadow_offset_px")
    shadow_blur_px: tuple[float, float] = look("tray", "shadow_blur_px")
    white_balance: tuple[float, float] = look("tray", "white_balance")
    exposure: tuple[float, float] = look("tray", "exposure")
    vignette: float = look("tray", "vignette")
    focus_blur: tuple[float, float] = look("tray", "focus_blur")
    motion_blur_share: float = look("tray", "motion_blur_share")
    motion_blur_px: tuple[float, float] = look("tray", "motion_blur_px")
    noise: tuple[float, float] = look("tray", "noise")
    shot_noise: float = look("tray", "shot_noise")
    jpeg_quality: tuple[int, int] = look("tray", "jpeg_quality")
    classes: Classes = look("tray", "classes")
    kinds: Kinds = look("tray", "kinds")

    def validate(self) -> None:
        """Raise ValueError naming the first setting that cannot make a frame."""
        pairs = ("scale_px_per_cm", "lead_len_cm", "resistor_saturation", "train_objects",
                 "pile_depth", "tray_cm", "tray_rim_cm", "scratches", "reflections", "fingers",
                 "shadow", "shadow_offset_px", "shadow_blur_px", "white_balance", "exposure",
                 "focus_blur", "motion_blur_px", "noise", "jpeg_quality")
        for k in pairs:
            lo, hi = getattr(self, k)
            if not 0 <= lo <= hi:
                raise ValueError(f"look.{k}={[lo, hi]}: needs 0 <= min <= max")
        if min(self.scale_px_per_cm) <= 0 or min(self.image_px) < 64:
            raise ValueError("look.scale_px_per_cm must be > 0 and look.image_px >= 64 px a side")
        if not 0 <= self.tilt_deg <= 30:
            raise ValueError(f"look.tilt_deg={self.tilt_deg}: must lie in [0, 30]")
        if len(self.cap_kinds) != 3 or abs(sum(self.cap_kinds) - 1) > 1e-6:
            raise ValueError(f"look.cap_kinds={list(self.cap_kinds)}: three shares summing to 1")
        check_kinds(self.classes, self.kinds)


def sample_tray_part(rng: np.random.Generator, label: str, look: TrayLook, scale: float) -> Part:
    """A part as the paper's look draws it at this frame's scale, with long bent leads."""
    paper = Look(px_per_cm=scale, size_spread=look.size_spread, lead_len_cm=look.lead_len_cm,
                 lead_w_cm=look.lead_w_cm, blue_resistor_share=look.blue_resistor_share,
                 kinds=look.kinds)
    p = sample_part(rng, label, paper, cap_kinds=look.cap_kinds)
    # Real tray parts: slim resistors (about 7 x 2.5 mm) and small black cans (5 x 11 mm) whose
    # printed stripe is grey, not white, and whose sleeve is nearer black than blue.
    if p.kind == "resistor":
        p.length, p.width = (float(scale * rng.uniform(*r)) for r in ((0.6, 0.8), (0.2, 0.28)))
        if tuple(look.resistor_saturation) != (1.0, 1.0) and p.colours[0][0] < p.colours[0][2]:
            # A beige body (bluer ones are the 5-band kind) towards its own grey: real tray
            # resistors are pale (gap's contrast). (1, 1) draws nothing: today's frames exactly.
            grey = p.colours[0].mean()
            p.colours[0] = grey + (p.colours[0] - grey) * rng.uniform(*look.resistor_saturation)
    elif p.kind == "electrolytic_lying":
        p.length, p.width = (float(scale * rng.uniform(*r)) for r in ((0.8, 1.2), (0.42, 0.6)))
    if p.kind.startswith("electrolytic"):
        p.colours[0] *= rng.uniform(0.45, 0.8)
        p.colours[1] = 0.45 * p.colours[1] + 0.55 * p.colours[0]
    if p.kind == "electrolytic_lying":
        p.print_seed = int(rng.integers(2**31))
    n = 3 if p.kind == "transistor" else 2
    kink = np.radians(look.lead_kink_deg)
    p.lead_kinks = tuple(float(k) for k in rng.uniform(-kink, kink, n))
    p.lead_kink_at = float(rng.uniform(0.2, 0.8))
    p.lead_scales = tuple(float(k) for k in rng.uniform(0.75, 1.0, n))  # trimmed unevenly
    return p


def _plane_to_image_pts(m, p: Part, pts: np.ndarray) -> np.ndarray:
    """Local part-frame points (n, 2) -> image points (n, 2)."""
    c, s = np.cos(p.angle), np.sin(p.angle)
    x = p.cx + pts[:, 0] * c - pts[:, 1] * s
    y = p.cy + pts[:, 0] * s + pts[:, 1] * c
    return np.stack(camera.apply(m, x, y), 1)


def lead_polylines(m, p: Part) -> list[np.ndarray]:
    """Each lead as an image polyline: out of the body, then bent at `lead_kink_at`."""
    out = []
    for j, (u0, v0, ang) in enumerate(lead_ends(p)):
        n = p.lead_len * (p.lead_scales[j] if p.lead_scales else 1.0)
        k = p.lead_kinks[j] if p.lead_kinks else 0.0
        f = p.lead_kink_at
        p1 = (u0 + f * n * np.cos(ang), v0 + f * n * np.sin(ang))
        p2 = (p1[0] + (1 - f) * n * np.cos(ang + k), p1[1] + (1 - f) * n * np.sin(ang + k))
        out.append(_plane_to_image_pts(m, p, np.array([(u0, v0), p1, p2])))
    return out


def _body(m, m_inv, p: Part, size):
    """The part's body in the image: (window, alpha, bgr) or None when it lies outside."""
    win = camera.image_window(m, p.cx, p.cy, body_radius(p) + 2, size)
    if win is None:
        return None
    x, y = camera.plane_grid(m_inv, *win)
    dx, dy = x - p.cx, y - p.cy
    ca, sa = np.cos(p.angle), np.sin(p.angle)
    u, v = dx * ca + dy * sa, -dx * sa + dy * ca
    sd, bgr, _ = render_local(p, u, v)
    if p.print_seed >= 0:
        _print_and_gloss(p, u, v, bgr)
    k = camera.local_scale(m, p.cx, p.cy)  # sd is in plane px: image px = k * plane px
    return win, np.clip(0.5 - sd * k, 0, 1), bgr


def _print_and_gloss(p: Part, u: np.ndarray, v: np.ndarray, bgr: np.ndarray) -> None:
    """A lying can's printed value (blocks of grey text) and the glossy line along its sleeve."""
    a, b = p.length / 2, p.width / 2
    r = np.random.default_rng(p.print_seed)
    ink = r.uniform(110, 190)
    for uc in np.linspace(-0.55, 0.45, 5) * a:
        for vc in (-0.35 * b, 0.05 * b):
            if r.random() < 0.55:
                cell = (np.abs(u - uc) < 0.08 * a) & (np.abs(v - vc) < 0.14 * b)
                bgr[cell] = ink
    side = r.choice([-1.0, 1.0])
    bgr += (r.uniform(30, 80) * np.exp(-(((v - side * 0.45 * b) / (0.1 * b)) ** 2)))[..., None]


def _leads_alpha(lines: list[np.ndarray], width: float, size) -> tuple[tuple, np.ndarray] | None:
    """Anti-aliased lead lines on the smallest window that holds them -> (window, alpha)."""
    w, h = size
    pts = np.vstack(lines)
    pad = int(np.ceil(width)) + 2
    x0, y0 = max(int(pts[:, 0].min()) - pad, 0), max(int(pts[:, 1].min()) - pad, 0)
    x1, y1 = min(int(pts[:, 0].max()) + pad, w), min(int(pts[:, 1].max()) + pad, h)
    if x0 >= x1 or y0 >= y1:
        return None
    mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
    shifted = [np.round((ln - (x0, y0)) * 16).astype(np.int32) for ln in lines]
    cv2.polylines(mask, shifted, False, 255, max(int(round(width)), 1), cv2.LINE_AA, shift=4)
    return (slice(y0, y1), slice(x0, x1)), mask.astype(np.float32) / 255


def workspace_to_plane(size: tuple[int, int], scale: float, spec: Markers) -> np.ndarray:
    """Workspace cm -> plane px with markers=true: the marked workspace is centred in the
    untilted view (the tilted camera still sees the plane's centre at the frame's)."""
    w, h = size
    ww, wh = spec.size_cm
    return np.array([[scale, 0, (w - ww * scale) / 2], [0, scale, (h - wh * scale) / 2],
                     [0, 0, 1.0]])


def _label_corners(spec: Markers) -> tuple[np.ndarray, np.ndarray]:
    """x, y (cm) of the 4 corners of each marker's white label, 16 points."""
    sq = np.array(spec.squares_cm(QUIET_CM))
    return sq[:, [0, 2, 2, 0]].ravel(), sq[:, [1, 1, 3, 3]].ravel()


def markers_misfit(look: TrayLook, spec: Markers) -> str | None:
    """Why the markers' labels could leave the frame (at the largest scale, at any tilt up to
    look.tilt_deg), or None when every frame shows them whole."""
    size = tuple(int(v) for v in look.image_px)
    s = float(max(look.scale_px_per_cm))
    xs, ys = _label_corners(spec)
    to_plane = workspace_to_plane(size, s, spec)
    for t in (0.0, look.tilt_deg / 2, look.tilt_deg):
        for a in np.linspace(0, 2 * np.pi, 24, endpoint=False):
            u, v = camera.apply(camera.tilt_homography(size, t, a) @ to_plane, xs, ys)
            if u.min() < 0 or v.min() < 0 or u.max() > size[0] or v.max() > size[1]:
                return (f"markers=true: the markers at workspace_cm={list(spec.size_cm)}'s "
                        f"corners leave the {size[0]}x{size[1]} frame at {s:g} px/cm (the top of "
                        f"look.scale_px_per_cm) tilted {t:g} degrees: use a smaller workspace_cm "
                        "or lower look.scale_px_per_cm")
    return None


BG_RES = 0.5  # resolution of the desk-and-tray image against the plane's (see TrayFrame)


class TrayFrame:
    """One frame's geometry, drawn from its stream before anything is rendered."""

    def __init__(self, rng: np.random.Generator, look: TrayLook, labels: list[str],
                 touch_share: float, gap_cm: float, spec: Markers | None = None):
        self.rng, self.look, self.spec = rng, look, spec
        self.size = tuple(int(v) for v in look.image_px)
        w, h = self.size
        self.scale = float(rng.uniform(*look.scale_px_per_cm))
        self.tilt = float(rng.uniform(0, look.tilt_deg))
        self.m = camera.tilt_homography(self.size, self.tilt, rng.uniform(0, 2 * np.pi))
        self.m_inv = np.linalg.inv(self.m)
        # The plane image covers what the tilted camera sees, with a margin, at BG_RES of the
        # plane's resolution: desk and tray are smooth, and the camera blurs them anyway.
        cx, cy = camera.apply(self.m_inv, np.array([0, w, w, 0.0]), np.array([0, 0, h, float(h)]))
        ox, oy = float(np.floor(cx.min())) - 8, float(np.floor(cy.min())) - 8
        self.to_plane_img = np.array([[BG_RES, 0, -ox * BG_RES], [0, BG_RES, -oy * BG_RES],
                                      [0, 0, 1.0]])
        pw, ph = (int(np.ceil((v.max() + 8 - o) * BG_RES)) for v, o in ((cx, ox), (cy, oy)))
        self.plane = desk.desk(rng, ph, pw, look.desk_wood_share)
        sb = self.scale * BG_RES
        fl = desk.tray(rng, self.plane, look, sb, ((w / 2 - ox) * BG_RES, (h / 2 - oy) * BG_RES))
        if rng.random() < look.desk_clutter_share:
            desk.desk_clutter(rng, self.plane, fl, sb)
        fx0, fy0, fx1, fy1 = fl.x0 / BG_RES + ox, fl.y0 / BG_RES + oy, fl.x1 / BG_RES + ox, \
            fl.y1 / BG_RES + oy
        # Parts lie on the floor where the camera sees it: floor and view, a margin inside both.
        margin = 0.25 * self.scale
        self.region = (max(fx0, cx[0], cx[3]) + margin, max(fy0, cy[0], cy[1]) + margin,
                       min(fx1, cx[1], cx[2]) - margin, min(fy1, cy[2], cy[3]) - margin)
        parts = [sample_tray_part(rng, lab, look, self.scale) for lab in labels]
        self.parts = [parts[k] for k in rng.permutation(len(parts))]
        rx0, ry0, rx1, ry1 = self.region
        # markers=true: the marked workspace's cm; parts keep off its markers' labels.
        self.ws_to_plane, keep_off = None, []
        if spec is not None:
            self.ws_to_plane = workspace_to_plane(self.size, self.scale, spec)
            (s, _, ox), (_, _, oy) = self.ws_to_plane[:2]
            keep_off = [(x0 * s + ox - rx0, y0 * s + oy - ry0, x1 * s + ox - rx0,
                         y1 * s + oy - ry0) for x0, y0, x1, y1 in spec.squares_cm(QUIET_CM)]
        self.touching = None
        for _ in range(50):
            t = place_scene(rng, self.parts, int(ry1 - ry0), int(rx1 - rx0), touch_share,
                            gap_cm * self.scale, touch_range=look.pile_depth, keepout=keep_off)
            if t is not None:
                self.touching = t
                break
        if self.touching is None:
            raise ValueError(f"{len(labels)} parts found no room on a tray floor of "
                             f"{(rx1 - rx0) / self.scale:.0f} x {(ry1 - ry0) / self.scale:.0f} cm")
        for p in self.parts:
            p.cx += rx0
            p.cy += ry0

    def render(self, keep=None) -> tuple[np.ndarray, list[int], list[list[int]]]:
        """Draw the frame -> (uint8 BGR image, indices of the parts drawn, their body boxes).

        `keep` draws only those parts; the stream draws the same either way, so the frame's
        light, hand and defects stay as they were (the simulated camera's re-render).
        """
        rng, look, (w, h) = self.rng, self.look, self.size
        img = cv2.warpPerspective(self.plane, self.m @ np.linalg.inv(self.to_plane_img), (w, h),
                                  flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        img = np.ascontiguousarray(img, np.float32)
        if self.spec is not None:  # printed labels lying on the desk and tray, under the parts
            markers.paint(img, self.m @ self.ws_to_plane, self.spec, label=True)
        idx = list(range(len(self.parts))) if keep is None else sorted(set(keep))
        # Lead brightness: tinned wire reads grey against the light floor, some shinier.
        lead_w = [float(rng.uniform(0.7, 1.0)) for _ in self.parts]
        drawn, shadow = [], np.zeros((h, w), np.float32)
        for i in idx:
            p = self.parts[i]
            body = _body(self.m, self.m_inv, p, self.size)
            width = p.lead_w * camera.local_scale(self.m, p.cx, p.cy)
            lines = lead_polylines(self.m, p)
            leads = _leads_alpha(lines, width, self.size) if lines else None
            for part, dark in ((body, 1.0), (leads, 0.5)):  # thin wire casts a faint shadow
                if part is not None:
                    np.maximum(shadow[part[0]], dark * part[1], out=shadow[part[0]])
            drawn.append((i, body, leads))
        ang, off = rng.uniform(0, 2 * np.pi), rng.uniform(*look.shadow_offset_px)
        m = np.float32([[1, 0, off * np.cos(ang)], [0, 1, off * np.sin(ang)]])
        shadow = cv2.GaussianBlur(cv2.warpAffine(shadow, m, (w, h)), (0, 0),
                                  rng.uniform(*look.shadow_blur_px))
        img *= cv2.merge([1 - rng.uniform(*look.shadow) * shadow] * 3)
        boxes = []
        for i, body, leads in drawn:
            if leads is not None:
                tile = img[leads[0]]
                tile += (LEAD_BGR * lead_w[i] - tile) * leads[1][..., None]
            win, a_body, bgr = body
            tile = img[win]
            tile += (bgr - tile) * a_body[..., None]
            ys, xs = np.nonzero(a_body >= 0.5)
            x0, y0 = win[1].start + xs.min(), win[0].start + ys.min()
            boxes.append([int(x0), int(y0), int(xs.max() - xs.min() + 1),
                          int(ys.max() - ys.min() + 1)])
        # Fingers keep clear of every part, drawn or not, so a re-render without some parts
        # draws the same hand (and the stream after it stays the same).
        clear = [[w.start for w in win[::-1]] + [win[1].stop - win[1].start,
                                                   win[0].stop - win[0].start]
                 for p in self.parts
                 if (win := camera.image_window(self.m, p.cx, p.cy, body_radius(p), self.size))]
        if self.spec is not None:  # nor do they cover a marker
            u, v = camera.apply(self.m @ self.ws_to_plane, *_label_corners(self.spec))
            for k in range(0, 16, 4):
                x0, y0 = int(u[k:k + 4].min()), int(v[k:k + 4].min())
                clear.append([x0, y0, int(u[k:k + 4].max()) + 1 - x0,
                              int(v[k:k + 4].max()) + 1 - y0])
        desk.draw_fingers(rng, img, desk.fingers(rng, self.size, look, self.scale, clear))
        return camera.photo(rng, img, look), idx, boxes

    def record(self, name: str, idx: list[int], boxes: list[list[int]]) -> dict:
        """The frame's truth: per object its body box, image centre and plane centre in cm."""
        s, objs = self.scale, []
        label, names = kind_classes(self.look.classes), class_names(self.look.classes)
        cm_to_px = self.m @ np.diag([s, s, 1.0])
        ox = oy = 0.0  # the cm origin: the untilted view's top-left, or the marked workspace's
        if self.ws_to_plane is not None:
            cm_to_px = self.m @ self.ws_to_plane
            ox, oy = self.ws_to_plane[0, 2], self.ws_to_plane[1, 2]
        for i, box in zip(idx, boxes, strict=True):
            p = self.parts[i]
            x, y = camera.apply(self.m, np.array([p.cx]), np.array([p.cy]))
            objs.append({
                "label": label[p.kind], "class_id": names.index(label[p.kind]),
                "kind": p.kind, "bbox": box,
                "center_px": [round(float(x[0]), 4), round(float(y[0]), 4)],
                "center_cm": [round((p.cx - ox) / s, 5), round((p.cy - oy) / s, 5)],
                "angle_deg": round(float(np.degrees(p.angle)) % 180, 3),
                "touching": bool(self.touching[i]),
            })
        w, h = self.size
        return {"file": name, "width": w, "height": h, "objects": objs,
                "px_per_cm": round(s, 4), "tilt_deg": round(self.tilt, 3),
                "cm_to_px": [[round(float(v), 9) for v in r] for r in cm_to_px / cm_to_px[2, 2]]}


def tray_frame(look: TrayLook, seed, n_parts: int | None, n_other: int, stem: str,
               touch_share: float, gap_cm: float, keep=None,
               spec: Markers | None = None) -> tuple[str, np.ndarray, dict, int]:
    """Frame `stem` from its seed: `n_parts` CAP/RES (mixed, as a scene; None: drawn from
    `look.train_objects`) and `n_other` OTHER; `spec`: the markers printed (scenes only)."""
    rng = np.random.default_rng(seed)
    if n_parts is None:
        n_parts = int(rng.integers(look.train_objects[0], look.train_objects[1] + 1))
    cap_share = rng.uniform(0.2, 0.8)
    labels = ["CAP" if rng.random() < cap_share else "RES" for _ in range(n_parts)]
    frame = TrayFrame(rng, look, labels + ["OTHER"] * n_other, touch_share, gap_cm, spec)
    img, idx, boxes = frame.render(keep)
    q = int(rng.integers(look.jpeg_quality[0], look.jpeg_quality[1] + 1))
    return stem, img, frame.record(f"{stem}.jpg", idx, boxes), q

