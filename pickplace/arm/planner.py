"""Detections in workspace cm -> pick sequences in arm coordinates: pure functions, no I/O.

A pick is an ordered list of moves (rise, approach, open, descend, close, lift, carry, lower,
release, lift) so that the runner, the limits check and the journal all see the same steps.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pickplace.arm.types import Move, Pick


@dataclass(frozen=True)
class Transform:
    """Workspace cm (x right, y down the image) -> arm xy: arm = scale * R(theta) * M * ws + offset.

    `mirror` flips the workspace y axis first: an image's y runs down while most arms' y runs away
    from the base, and no rotation can undo a flip of handedness.
    """

    offset: tuple[float, float] = (0.0, 0.0)
    rotation_deg: float = 0.0
    scale: float = 10.0  # arm units (mm) per workspace cm
    mirror: bool = False

    def matrix(self) -> np.ndarray:
        t = math.radians(self.rotation_deg)
        r = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
        m = np.diag([1.0, -1.0 if self.mirror else 1.0])
        return self.scale * r @ m

    def apply(self, ws_cm: Sequence[float]) -> tuple[float, float]:
        # plain floats: this runs per object between a frame and its first command
        t = math.radians(self.rotation_deg)
        c, s = self.scale * math.cos(t), self.scale * math.sin(t)
        x, y = float(ws_cm[0]), float(ws_cm[1]) * (-1.0 if self.mirror else 1.0)
        return c * x - s * y + float(self.offset[0]), s * x + c * y + float(self.offset[1])


class FitError(ValueError):
    """Too few or degenerate point pairs for a transform fit."""


def fit(points_ws_cm: Sequence[Sequence[float]], points_arm: Sequence[Sequence[float]]):
    """Least-squares similarity (Umeyama) from >= 3 pairs; returns (Transform, rms residual).

    Both handednesses are tried and the better kept; collinear or coincident workspace points are
    rejected since they leave the rotation (or the flip) undetermined.
    """
    a = np.asarray(points_ws_cm, float)
    b = np.asarray(points_arm, float)
    if a.ndim != 2 or b.shape[:1] != a.shape[:1] or a.shape[0] < 3:
        raise FitError(f"need >= 3 point pairs with matching counts, got {len(a)} and {len(b)}")
    a, b = a[:, :2], b[:, :2]
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise FitError("point pairs hold NaN or Inf")
    ca, cb = a - a.mean(0), b - b.mean(0)
    sv = np.linalg.svd(ca, compute_uv=False)
    if sv[-1] < 1e-6 * max(sv[0], 1e-12) or sv[0] < 1e-9:
        raise FitError("workspace points are collinear or coincident: the fit is degenerate")
    best = None
    for mirror in (False, True):
        am = ca * [1.0, -1.0 if mirror else 1.0]
        u, s, vt = np.linalg.svd(cb.T @ am)
        d = np.sign(np.linalg.det(u @ vt)) or 1.0
        r = u @ np.diag([1.0, d]) @ vt
        scale = float((s * [1.0, d]).sum() / (am**2).sum())
        if scale <= 0:
            continue
        theta = math.degrees(math.atan2(r[1, 0], r[0, 0]))
        off = b.mean(0) - scale * r @ (a.mean(0) * [1.0, -1.0 if mirror else 1.0])
        t = Transform((float(off[0]), float(off[1])), theta, scale, mirror)
        res = b - np.array([t.apply(p) for p in a])
        rms = float(np.sqrt((res**2).sum(1).mean()))
        if best is None or rms < best[1] - 1e-9:
            best = (t, rms)
    if best is None:
        raise FitError("no similarity transform fits these pairs")
    return best


@dataclass(frozen=True)
class Heights:
    travel_z: float  # carried at this height between points
    approach_z: float  # hover above the pick before descending
    pick_z: float  # gripper height at which the object is gripped
    lift_z: float  # lifted to after gripping and after releasing


def pick_moves(target, bin_xyz, h: Heights, speed: float, slow: float) -> tuple[Move, ...]:
    tx, ty, _ = target
    bx, by, bz = bin_xyz
    return (
        Move("rise", "move", z=h.travel_z, speed=speed),
        Move("approach", "move", tx, ty, h.approach_z, speed),
        Move("open", "grip", close=False),
        Move("descend", "move", tx, ty, h.pick_z, slow),
        Move("grip", "grip", close=True),
        Move("lift", "move", tx, ty, h.lift_z, slow),
        Move("carry", "move", bx, by, max(h.lift_z, bz), speed),
        Move("lower", "move", bx, by, bz, slow),
        Move("release", "grip", close=False),
        Move("clear", "move", bx, by, max(h.lift_z, bz), slow),
        Move("settle", "wait"),
    )


def plan(
    detections: Sequence[Mapping],
    transform: Transform,
    bins: Mapping[str, Sequence[float]],
    heights: Heights,
    speed: float,
    speed_cap: float,
    slow_share: float = 0.5,
    min_score: float = 0.0,
) -> tuple[list[Pick], list[str]]:
    """Picks for the detections with a bin, in a stable order; and why any were skipped.

    A detection labelled OTHER (rejected as neither class) has no bin unless `bins` gives it one,
    so it stays on the table. Picks go highest score first (the surest parts before a nudge can
    move the doubtful ones), ties by x then y, so that the order (and so the pick ids) does not
    depend on the detector's output order; a resumed job must recognise its own picks.
    """
    speed = min(float(speed), float(speed_cap))
    slow = speed * slow_share
    skipped, todo = [], []
    for j, d in enumerate(detections):
        lab = d.get("label")
        if lab not in bins:
            skipped.append(f"detection {j}: label {lab!r} has no bin")
            continue
        if d.get("score") is not None and d["score"] < min_score:
            skipped.append(f"detection {j}: score {d['score']:.2f} < min_score {min_score}")
            continue
        score = 1.0 if d.get("score") is None else float(d["score"])
        todo.append((tuple(float(v) for v in d["center_cm"]), lab, round(score, 6)))
    todo.sort(key=lambda t: (-t[2], round(t[0][0], 3), round(t[0][1], 3), t[1]))
    picks = []
    for k, (c, lab, _) in enumerate(todo):
        tx, ty = transform.apply(c)
        target = (tx, ty, heights.pick_z)
        b = tuple(float(v) for v in bins[lab])
        picks.append(
            Pick(f"p{k:03d}", lab, c, target, b, pick_moves(target, b, heights, speed, slow))
        )
    return picks, skipped


def job_id(image: str, picks: Sequence[Pick]) -> str:
    """A stable name for a job: the same frame and plan give the same id (what resume keys on)."""
    blob = json.dumps([image, [p.summary() for p in picks]], sort_keys=True, default=list)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]
