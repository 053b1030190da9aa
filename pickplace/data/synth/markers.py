"""The four calibration markers printed at the workspace corners (`markers=true`).

Where they lie and what they look like is pickplace/vision/calibration.py's convention (ids 0-3
at TL, TR, BR, BL, outer corner on the workspace corner, its dictionary's patterns): this module
only prints them. A marker is drawn through any homography from workspace cm to image px, by the
ink each pixel's sub-samples land on, so its edges are exact on a flat sheet (look=paper) and in
a tilted camera's frame (look=tray) alike. Image px follow the generator's convention: pixel i
covers [i, i + 1).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pickplace.data.synth.camera import apply
from pickplace.vision.calibration import DEFAULT_MARKERS, IDS, marker_cells, marker_corners_cm

SUPER = 4  # sub-samples per pixel side: a cell edge's coverage to 1/16
INK = np.array((28, 28, 30), np.float32)  # a laser print's black
PAPER = np.array((238, 240, 236), np.float32)  # the white label a marker is printed on
# Parts and hands keep this far from a marker (and look=tray's label is this much wider than it):
# ArUco finds a marker by a white ring around its black border.
QUIET_CM = 0.6


class Markers(NamedTuple):
    """The four markers of a workspace: its size between their outer corners, their side."""

    size_cm: tuple[float, float]
    marker_cm: float
    name: str = DEFAULT_MARKERS

    def squares_cm(self, grow: float = 0.0) -> list[tuple[float, float, float, float]]:
        """Each marker's square (x0, y0, x1, y1) in workspace cm, grown by `grow` each side."""
        out = []
        for c in marker_corners_cm(self.size_cm, self.marker_cm).values():
            (x0, y0), (x1, y1) = c.min(0), c.max(0)
            out.append((x0 - grow, y0 - grow, x1 + grow, y1 + grow))
        return out


def _window(h: np.ndarray, square, shape) -> tuple[slice, slice] | None:
    """The image window that holds a cm square's image under `h`, or None outside the image."""
    x0, y0, x1, y1 = square
    u, v = apply(h, np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1]))
    c0, c1 = max(int(np.floor(u.min())) - 1, 0), min(int(np.ceil(u.max())) + 1, shape[1])
    r0, r1 = max(int(np.floor(v.min())) - 1, 0), min(int(np.ceil(v.max())) + 1, shape[0])
    return (slice(r0, r1), slice(c0, c1)) if r0 < r1 and c0 < c1 else None


def _samples_cm(h_inv: np.ndarray, win: tuple[slice, slice]) -> tuple[np.ndarray, np.ndarray]:
    """Workspace cm of SUPER x SUPER sub-samples per pixel of `win`: (rows, cols, SUPER^2)."""
    ys, xs = win
    off = (np.arange(SUPER) + 0.5) / SUPER
    y = (np.arange(ys.start, ys.stop)[:, None] + off[None, :]).ravel()
    x = (np.arange(xs.start, xs.stop)[:, None] + off[None, :]).ravel()
    yy, xx = np.meshgrid(y, x, indexing="ij")
    u, v = apply(h_inv, xx, yy)
    shape = (ys.stop - ys.start, SUPER, xs.stop - xs.start, SUPER)
    lay = lambda a: a.reshape(shape).transpose(0, 2, 1, 3).reshape(*shape[::2], -1)  # noqa: E731
    return lay(u), lay(v)


def paint(img: np.ndarray, cm_to_img: np.ndarray, spec: Markers, label: bool = False) -> None:
    """Print the four markers onto the float BGR image `img` in place, through `cm_to_img`.

    `label`: first a white label QUIET_CM wider than each marker, for a surface that is not
    white paper already (look=tray's desk and tray); on look=paper's sheet the sheet is the white.
    """
    h_inv = np.linalg.inv(cm_to_img)
    m = float(spec.marker_cm)
    squares = spec.squares_cm(QUIET_CM if label else 0.0)
    for i, sq in zip(IDS, squares, strict=True):
        win = _window(cm_to_img, sq, img.shape)
        if win is None:
            continue
        u, v = _samples_cm(h_inv, win)
        tile = img[win]
        if label:
            on = (u >= sq[0]) & (u < sq[2]) & (v >= sq[1]) & (v < sq[3])
            tile += (PAPER - tile) * on.mean(-1, dtype=np.float32)[..., None]
        cells = marker_cells(spec.name, i)
        n = cells.shape[0]
        x0, y0 = (sq[0] + QUIET_CM, sq[1] + QUIET_CM) if label else sq[:2]
        cx, cy = np.floor((u - x0) / m * n).astype(int), np.floor((v - y0) / m * n).astype(int)
        inside = (cx >= 0) & (cx < n) & (cy >= 0) & (cy < n)
        black = np.zeros(u.shape, bool)
        black[inside] = cells[cy[inside], cx[inside]]
        tile += (INK - tile) * black.mean(-1, dtype=np.float32)[..., None]
