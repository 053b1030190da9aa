"""Hand-eye: workspace cm -> arm coordinates from the points a person touched with the gripper.

The markers' convention (pickplace/vision/calibration.py) puts each marker's outer corner on a
workspace corner, so the four corners are points whose cm are known without measuring: jog the
gripper onto each, note the arm's position ("here"), and the point-pair fit of `arm.transform`
(`planner.fit`, a least-squares similarity) gives the transform, with each point's residual in mm
(a residual far above the others is a corner touched wrongly).

The result is an arm transform file, which `arm.transform.file=FILE` makes deploy (and the Cell
page) use instead of `arm.transform`'s numbers. `read_transform` is the one reader of that file.
On the simulated arm, `arm.transform`'s numbers stay where the sim puts the parts (its truth), so a
wrong file sorts wrongly there as it would on a real desk.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pickplace.arm.planner import FitError, Transform, fit
from pickplace.atomic import write_file
from pickplace.errors import UserError

KIND = "pickplace-arm-transform"
FORMAT = 1
CORNERS = ("top-left", "top-right", "bottom-right", "bottom-left")  # markers 0, 1, 2, 3


def corners_cm(size_cm: Sequence[float]) -> list[tuple[float, float]]:
    """The workspace corners in cm, in marker order: where each marker's outer corner lies."""
    w, h = float(size_cm[0]), float(size_cm[1])
    return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]


def fit_pairs(ws_cm: Sequence[Sequence[float]], arm_xy: Sequence[Sequence[float]]) -> dict:
    """The transform fitted to the pairs, its rms and each point's residual (mm); ValueError when
    the pairs fix no transform (fewer than 3, or in a line)."""
    try:
        tr, rms = fit([list(p) for p in ws_cm], [list(p)[:2] for p in arm_xy])
    except FitError as e:
        raise ValueError(str(e)) from None
    res = [math.dist(tr.apply(w), a[:2]) for w, a in zip(ws_cm, arm_xy, strict=True)]
    return {"offset": [float(v) for v in tr.offset], "rotation_deg": float(tr.rotation_deg),
            "scale": float(tr.scale), "mirror": bool(tr.mirror), "rms_mm": float(rms),
            "residuals_mm": [float(r) for r in res],
            "points_ws_cm": [[float(v) for v in p] for p in ws_cm],
            "points_arm": [[float(v) for v in p] for p in arm_xy]}


def write_transform(path: str | Path, result: dict[str, Any]) -> Path:
    """`result` (from `fit_pairs`) as an arm transform file, written whole or not at all."""
    body = {"kind": KIND, "format": FORMAT, **result}
    write_file(Path(path), (json.dumps(body, indent=2) + "\n").encode())
    return Path(path)


def read_transform(path: str | Path) -> Transform:
    """The arm transform file `path`; a missing or malformed one is one UserError naming it."""
    name = f"arm.transform.file={path}"
    try:
        d = json.loads(Path(path).expanduser().read_text())
    except FileNotFoundError:
        raise UserError(f"{name}: no such file") from None
    except (OSError, ValueError) as e:
        raise UserError(f"{name}: cannot read it ({e})") from None
    if not isinstance(d, dict) or d.get("kind") != KIND:
        raise UserError(f"{name}: not an arm transform file (want \"kind\": \"{KIND}\")")
    if d.get("format") != FORMAT:
        raise UserError(f"{name}: format {d.get('format')!r}; this version reads {FORMAT}")
    try:
        off = tuple(float(v) for v in d["offset"])
        tr = Transform(off, float(d["rotation_deg"]), float(d["scale"]), bool(d["mirror"]))
    except (KeyError, TypeError, ValueError) as e:
        raise UserError(f"{name}: missing or malformed {e}") from None
    if len(off) != 2 or not all(math.isfinite(v) for v in (*off, tr.rotation_deg, tr.scale)) \
            or tr.scale <= 0:
        raise UserError(f"{name}: offset must be two numbers and scale a positive number")
    return tr
