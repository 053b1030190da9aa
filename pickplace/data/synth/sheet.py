"""look=paper's scenes through a camera (`markers=true`, `look.tilt_deg=`): the sheet on a desk.

The sheet is drawn as for a flat scene (scene.draw: the workspace, its parts and their shadows),
with a white border of paper PAPER_BORDER_CM wide outside the workspace, where the markers find
their white ring, and with markers=true the four markers printed at the workspace corners. It lies
on a desk and is seen by a camera turned by up to look.tilt_deg towards a random side
(camera.tilt_homography: a true perspective). The frame is the untilted view of the workspace
with a margin of border and desk around it, wide enough that the whole sheet stays in view at the
largest tilt. One warp takes the drawn plane into the frame; then the camera's lighting, blur and
noise (scene.degrade) act on the frame, in its pixels.

Truth is exact under the tilt: each box is the box of the frame pixels whose centres see the body
(its signed distance <= 0 on the plane, as look=tray's boxes), each centre is the plane centre
projected, and the record keeps the homography workspace cm -> frame px (`cm_to_px`). Plane px
are workspace px (cm times px_per_cm, origin at the workspace's top-left corner).
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import cv2
import numpy as np

from pickplace.data.synth import camera, desk, markers
from pickplace.data.synth.parts import Part, render_local
from pickplace.data.synth.scene import Look, body_radius, degrade, draw

PAPER_BORDER_CM = 1.5  # white paper outside the workspace: three cells of a 3 cm marker
FRAME_MARGIN_CM = 3.0  # the untilted frame's least margin around the workspace (border + desk)
DESK_WOOD_SHARE = 0.3  # as look=tray's default: the rest grey to blue-black desks


@lru_cache(maxsize=16)
def frame_margin_px(px_per_cm: float, tilt_deg: float, w: int, h: int) -> int:
    """The frame's margin (px) around a w x h px workspace: the least, in steps of 0.5 cm from
    FRAME_MARGIN_CM, that keeps the whole sheet in view at any tilt up to `tilt_deg` (a tilt
    stretches the far side of the view outwards)."""
    b = PAPER_BORDER_CM * px_per_cm
    azimuths = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    for k in range(120):
        mg = int(round((FRAME_MARGIN_CM + 0.5 * k) * px_per_cm))
        size = (w + 2 * mg, h + 2 * mg)
        xs = np.array([mg - b, mg + w + b, mg + w + b, mg - b])
        ys = np.array([mg - b, mg - b, mg + h + b, mg + h + b])
        if all(_inside(camera.apply(camera.tilt_homography(size, t, a), xs, ys), size)
               for t in (tilt_deg / 2, tilt_deg) for a in azimuths):
            return mg
    raise ValueError(f"look.tilt_deg={tilt_deg:g}: the sheet does not stay in view; tilt less")


def _inside(uv: tuple[np.ndarray, np.ndarray], size: tuple[int, int]) -> bool:
    u, v = uv
    return bool(u.min() >= 0 and v.min() >= 0 and u.max() <= size[0] and v.max() <= size[1])


class SheetFrame:
    """One scene's camera, drawn from the scene's stream before anything is rendered."""

    def __init__(self, rng: np.random.Generator, look: Look, ws_px: tuple[int, int]):
        self.look, self.ws_px = look, ws_px
        w, h = ws_px
        self.tilt = float(rng.uniform(0, look.tilt_deg))
        azimuth = rng.uniform(0, 2 * np.pi)
        mg = frame_margin_px(float(look.px_per_cm), float(look.tilt_deg), w, h)
        self.size = (w + 2 * mg, h + 2 * mg)
        shift = np.array([[1, 0, mg], [0, 1, mg], [0, 0, 1.0]])
        m = camera.tilt_homography(self.size, self.tilt, azimuth) @ shift
        self.m = m / m[2, 2]  # plane px -> frame px
        self.m_inv = np.linalg.inv(self.m)

    def render(self, rng: np.random.Generator, parts: list[Part],
               spec: markers.Markers | None) -> tuple[np.ndarray, list[list[int]]]:
        """The frame (uint8 BGR) and the parts' body boxes in it."""
        look, (w, h) = self.look, self.ws_px
        s = look.px_per_cm
        b = int(round(PAPER_BORDER_CM * s))
        on_sheet = [replace(p, cx=p.cx + b, cy=p.cy + b) for p in parts]  # sheet px: border first
        to_sheet = np.array([[s, 0, b], [0, s, b], [0, 0, 1.0]])
        paint = None if spec is None else (lambda img: markers.paint(img, to_sheet, spec))
        sheet, _ = draw(rng, on_sheet, h + 2 * b, w + 2 * b, look, paint)
        # The desk under the whole view, the sheet pasted on it: one plane image, one warp.
        fw, fh = self.size
        u, v = camera.apply(self.m_inv, np.array([0, fw, fw, 0.0]), np.array([0, 0, fh, fh]))
        ox, oy = int(np.floor(u.min())) - 4, int(np.floor(v.min())) - 4
        pw, ph = int(np.ceil(u.max())) + 4 - ox, int(np.ceil(v.max())) + 4 - oy
        plane = desk.desk(rng, ph, pw, DESK_WOOD_SHARE)
        r0, c0 = -b - oy, -b - ox  # the sheet's top-left pixel in the plane image (>= 4)
        plane[r0:r0 + sheet.shape[0], c0:c0 + sheet.shape[1]] = sheet
        # warpPerspective puts pixel centres at integers, the generator at i + 0.5: shift both.
        to_plane = np.array([[1, 0, ox + 0.5], [0, 1, oy + 0.5], [0, 0, 1.0]])
        from_frame = np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1.0]])
        img = cv2.warpPerspective(plane, from_frame @ self.m @ to_plane, self.size,
                                  flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        return degrade(rng, img, look), [self.box(p) for p in parts]

    def box(self, p: Part) -> list[int]:
        """[x, y, w, h] of the frame pixels whose centres see the part's body."""
        win = camera.image_window(self.m, p.cx, p.cy, body_radius(p) + 2, self.size)
        x, y = camera.plane_grid(self.m_inv, *win)
        dx, dy = x - p.cx, y - p.cy
        ca, sa = np.cos(p.angle), np.sin(p.angle)
        sd, _, _ = render_local(p, dx * ca + dy * sa, -dx * sa + dy * ca)
        ys, xs = np.nonzero(sd <= 0)
        return [int(win[1].start + xs.min()), int(win[0].start + ys.min()),
                int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]

    def record_extra(self) -> dict:
        """What the frame's record adds, as look=tray's: scale, tilt, workspace cm -> frame px."""
        s = self.look.px_per_cm
        h = self.m @ np.diag([s, s, 1.0])
        return {"px_per_cm": round(s, 4), "tilt_deg": round(self.tilt, 3),
                "cm_to_px": [[round(float(v), 9) for v in r] for r in h / h[2, 2]]}
