"""Calibration by markers: four ArUco markers at the workspace corners -> frame px -> workspace cm.

The convention (configs/calibrate.yaml, README "Calibration by markers"): marker ids 0, 1, 2, 3
lie at the workspace's top-left, top-right, bottom-right and bottom-left corners, each printed
upright (its own top edge towards the workspace's top edge) and inside the workspace, with its
outer corner ON the workspace corner: marker 0 spans [0, m] x [0, m] cm, marker 2
[W - m, W] x [H - m, H]. So the four workspace corners are themselves measured points, and the
markers need a white margin around them outside the workspace (ArUco finds a marker by its black
border against white: a black-on-dark marker is not seen).

All 16 marker corners feed one least-squares homography, so a marker's small detection error is
averaged out instead of being taken as exact (the 4-corner `workspace.corners_px` fit). Pixels
are OpenCV's: (0, 0) is the centre of the frame's top-left pixel, as ArUco reports corners.

Fitting and applying are pure functions over arrays; `read_calibration` is the one place a
calibration file is read (the entry points and the runtime call it), `Calibration.to_dict` what
`python -m pickplace.calibrate` writes.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pickplace.errors import UserError

FORMAT = 1
KIND = "pickplace-calibration"
IDS = (0, 1, 2, 3)  # TL, TR, BR, BL of the workspace
DEFAULT_MARKERS = "aruco_4x4_50"  # configs/calibrate.yaml's, and what the generator prints
CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")
# Our names -> OpenCV's predefined dictionaries (the schema lists the same names).
DICTIONARIES = {f"aruco_{g}_{n}": f"DICT_{g.upper()}_{n}"
                for g in ("4x4", "5x5", "6x6", "7x7") for n in (50, 100, 250, 1000)}


def dictionary(name: str) -> cv2.aruco.Dictionary:
    """OpenCV's predefined ArUco dictionary of one of our names (`aruco_4x4_50`, ...)."""
    if name not in DICTIONARIES:
        raise UserError(f"markers={name}: unknown; choose one of {', '.join(DICTIONARIES)}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARIES[name]))


def marker_cells(name: str, i: int) -> np.ndarray:
    """Marker `i`'s printed pattern as a (n, n) grid of cells, True where black, its one-cell
    black border included (n = the dictionary's bits + 2), top row first as printed upright."""
    d = dictionary(name)
    n = d.markerSize + 2
    return cv2.aruco.generateImageMarker(d, i, n) == 0


def marker_corners_cm(size_cm: tuple[float, float], marker_cm: float) -> dict[int, np.ndarray]:
    """Each marker's 4 corners in workspace cm, in ArUco's order (the marker's own TL, TR, BR,
    BL; printed upright these are the workspace's directions), by the convention above."""
    w, h = (float(v) for v in size_cm)
    m = float(marker_cm)
    if not (0 < m and 2 * m <= min(w, h)):
        raise UserError(f"marker_cm={m:g}: four markers must fit in workspace.size_cm="
                        f"[{w:g},{h:g}] (at most half the shorter side)")
    square = np.array([[0, 0], [m, 0], [m, m], [0, m]], np.float64)
    origins = {0: (0, 0), 1: (w - m, 0), 2: (w - m, h - m), 3: (0, h - m)}
    return {i: square + np.array(o, np.float64) for i, o in origins.items()}


def detect_markers(bgr: np.ndarray, markers: str) -> dict[int, np.ndarray]:
    """Marker id -> its 4 corners (4, 2) in frame pixels, sub-pixel refined, for every marker
    of the dictionary seen in the frame; an id seen twice is an error (which one is ours?)."""
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY) if bgr.ndim == 3 else bgr
    params = cv2.aruco.DetectorParameters()
    # Contour corners sit on the border's outermost dark pixels, ~0.5 px inside the true edge;
    # sub-pixel refinement finds the edge itself (a consistent shrink would bias the fit).
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary(markers), params).detectMarkers(gray)
    found: dict[int, np.ndarray] = {}
    for c, i in zip(corners, [] if ids is None else ids.ravel().tolist(), strict=True):
        if i in found:
            raise UserError(f"marker id {i} seen twice in the frame: show each id once")
        found[int(i)] = np.asarray(c, np.float64).reshape(4, 2)
    return found


def apply_homography(h: np.ndarray, points) -> np.ndarray:
    """(N, 2) points mapped by the 3x3 homography `h`."""
    p = np.asarray(points, np.float64).reshape(-1, 2)
    q = p @ h[:, :2].T + h[:, 2]
    return q[:, :2] / q[:, 2:3]


def local_px_per_cm(px_to_cm: np.ndarray, point) -> float:
    """Frame pixels per cm around a frame point: 1 / sqrt of the homography's local area scale
    (cm^2 per px^2, the Jacobian's determinant), the geometric mean of the two axes' scales."""
    x, y = (float(v) for v in point)
    e = 1.0
    p = apply_homography(px_to_cm, [[x, y], [x + e, y], [x, y + e]])
    jx, jy = (p[1] - p[0]) / e, (p[2] - p[0]) / e
    return 1.0 / math.sqrt(abs(jx[0] * jy[1] - jx[1] * jy[0]))


@dataclass(frozen=True, eq=False)
class Calibration:
    """A fitted frame px -> workspace cm homography and what it was fitted on."""

    px_to_cm: np.ndarray  # 3x3, h33 = 1
    image_size: tuple[int, int]  # (w, h) of the frames it holds for
    size_cm: tuple[float, float]
    markers: str = DEFAULT_MARKERS
    marker_cm: float = 0.0
    ids: tuple[int, ...] = IDS
    error_mm: tuple[float, float] = (0.0, 0.0)  # median, max over the marker corners
    path: str | None = None  # the file it was read from, for messages

    def __post_init__(self) -> None:
        h = np.array(self.px_to_cm, np.float64)
        if h.shape != (3, 3) or not np.all(np.isfinite(h)) or abs(np.linalg.det(h)) < 1e-15:
            raise ValueError("px_to_cm must be a finite invertible 3x3 matrix")
        h.setflags(write=False)
        object.__setattr__(self, "px_to_cm", h)
        object.__setattr__(self, "image_size", tuple(int(v) for v in self.image_size))
        object.__setattr__(self, "size_cm", tuple(float(v) for v in self.size_cm))

    @property
    def px_per_cm(self) -> float:
        """The frame's scale at its centre: what size filters and the learned detector use."""
        w, h = self.image_size
        return local_px_per_cm(self.px_to_cm, ((w - 1) / 2, (h - 1) / 2))

    def check_frame(self, shape: tuple[int, ...]) -> None:
        """A homography holds for the resolution it was fitted at only: refuse another."""
        fw, fh = int(shape[1]), int(shape[0])
        if (fw, fh) != self.image_size:
            w, h = self.image_size
            raise UserError(f"workspace.calibration={self.path or '<given>'} was fitted on "
                            f"{w}x{h} frames, this frame is {fw}x{fh}: calibrate at this size")

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT, "kind": KIND,
            "image_size": list(self.image_size), "size_cm": list(self.size_cm),
            "markers": self.markers, "marker_cm": self.marker_cm, "ids": list(self.ids),
            "px_to_cm": self.px_to_cm.tolist(),
            "reprojection_error_mm": {"median": self.error_mm[0], "max": self.error_mm[1]},
        }


def fit_calibration(found: dict[int, np.ndarray], image_size: tuple[int, int],
                    size_cm: tuple[float, float], marker_cm: float,
                    markers: str = DEFAULT_MARKERS) -> Calibration:
    """The least-squares homography taking the 16 detected corners of markers 0-3 to their cm.

    The error is each corner's distance, once mapped, from where the convention puts it: in mm,
    since that is what a pick misses by.
    """
    missing = [i for i in IDS if i not in found]
    if missing:
        seen = sorted(found)
        raise UserError(
            f"marker id{'s' if len(missing) > 1 else ''} "
            f"{', '.join(f'{i} ({CORNER_NAMES[i]})' for i in missing)} not found in the frame"
            f" (seen: {', '.join(map(str, seen)) if seen else 'none'}; {markers})")
    want = marker_corners_cm(size_cm, marker_cm)
    px = np.concatenate([found[i] for i in IDS])
    cm = np.concatenate([want[i] for i in IDS])
    h, _ = cv2.findHomography(px, cm, 0)  # 0: least squares over all points, no outlier rejection
    if h is None:
        raise UserError("the marker corners give no homography (markers in a line?)")
    err = np.linalg.norm(apply_homography(h, px) - cm, axis=1) * 10.0
    return Calibration(h / h[2, 2], image_size, size_cm, markers, float(marker_cm), IDS,
                       (float(np.median(err)), float(err.max())))


def from_dict(d: dict[str, Any], path: str | None = None) -> Calibration:
    """A calibration file's contents -> Calibration; ValueError says what is wrong."""
    if not isinstance(d, dict) or d.get("kind") != KIND:
        raise ValueError(f"not a calibration file (want \"kind\": \"{KIND}\")")
    if d.get("format") != FORMAT:
        raise ValueError(f"format {d.get('format')!r}: this version reads format {FORMAT}")
    try:
        err = d.get("reprojection_error_mm") or {}
        size = tuple(int(v) for v in d["image_size"])
        size_cm = tuple(float(v) for v in d["size_cm"])
        if len(size) != 2 or len(size_cm) != 2 or min(size) < 1 or min(size_cm) <= 0:
            raise ValueError("image_size and size_cm must be two positive numbers each")
        return Calibration(np.asarray(d["px_to_cm"], np.float64), size, size_cm,
                           str(d.get("markers", "")), float(d.get("marker_cm", 0.0)),
                           tuple(int(v) for v in d.get("ids", IDS)),
                           (float(err.get("median", 0.0)), float(err.get("max", 0.0))), path)
    except (KeyError, TypeError) as e:
        raise ValueError(f"missing or malformed {e}") from None


def write_calibration(path: str | Path, cal: Calibration, source: str) -> Path:
    """`cal` as a calibration file (what `read_calibration` reads), with the `source` it was
    fitted on; written whole or not at all. The command and the studio's Calibrate page both
    write through here."""
    from pickplace.atomic import write_file

    body = {**cal.to_dict(), "source": source}
    write_file(Path(path), (json.dumps(body, indent=2) + "\n").encode())
    return Path(path)


def read_calibration(path: str | Path) -> Calibration:
    """The calibration file `path` (written by `python -m pickplace.calibrate`); a missing or
    malformed file is one UserError naming it."""
    name = f"workspace.calibration={path}"
    try:
        d = json.loads(Path(path).expanduser().read_text())
    except FileNotFoundError:
        raise UserError(f"{name}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise UserError(f"{name}: cannot read it ({e})") from None
    try:
        return from_dict(d, str(path))
    except ValueError as e:
        raise UserError(f"{name}: {e}") from None
