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

    def to_ws(self, arm_xy: Sequence[float]) -> tuple[float, float]:
        """The inverse: an arm xy -> workspace cm (where the live view draws the tool)."""
        d = np.asarray(arm_xy[:2], float) - np.asarray(self.offset, float)
        x, y = np.linalg.solve(self.matrix(), d)
        return float(x), float(y)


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


def body_yaw_arm(angle_deg: float, transform: Transform) -> float:
    """The body's long axis (image degrees, +x towards +y) as an arm-frame angle in degrees.

    The workspace's axes are the image's (x right, y down: eq. 12 and the resized frame), so the
    image direction is a workspace direction; it goes through the transform's linear part as a
    vector, because a mirror reverses the sense of angles and no offset may touch a direction.
    """
    t = math.radians(float(angle_deg))
    v = transform.matrix() @ np.array([math.cos(t), math.sin(t)])
    return math.degrees(math.atan2(float(v[1]), float(v[0])))


def grasp_yaw(angle_deg: float, transform: Transform, wrist: Sequence[float],
              home_yaw: float = 0.0) -> float:
    """The wrist yaw that closes the jaws across the body, in the wrist's range if it can be.

    A parallel gripper is symmetric, so yaw and yaw + 180 are the same grasp: of the candidates
    the one inside `wrist` nearest `home_yaw` is taken (a tie goes to the larger, so that
    (home - 90, home + 90] is the range an unlimited wrist sees). When none fits, the nearest
    is returned anyway, so that the limits check refuses the job rather than the grasp changing.
    """
    y = body_yaw_arm(angle_deg, transform) + 90.0
    y = home_yaw + 90.0 - (home_yaw + 90.0 - y) % 180.0  # into (home - 90, home + 90]
    cands = [y - 180.0, y, y + 180.0, y + 360.0, y - 360.0]
    lo, hi = float(wrist[0]), float(wrist[1])
    inside = [c for c in cands if lo <= c <= hi]
    pool = inside or cands
    best = min(pool, key=lambda c: (round(abs(c - home_yaw), 9), -c))
    return round(best, 3) + 0.0  # no -0.0 on the wire


CARRY_YAWS = ("home", "grip")


def pick_moves(target, bin_xyz, h: Heights, speed: float, slow: float,
               yaw: float | None = None, home_yaw: float = 0.0,
               carry_yaw: str = "home") -> tuple[Move, ...]:
    """The steps of one pick; with a yaw the wrist turns above the part and back to `home_yaw`.

    The yaw rides on every motion line near the part (approach, descend, lift), so each of
    them says the grasp it belongs to. `carry_yaw` says when the wrist turns back: "home" on
    the carry (the place and the next pick start from the yaw an unoriented pick has), "grip"
    only once the part is let go (the clear): a wrist that turns while carrying swings what it
    holds, and a part held by friction alone (a ceramic disc by its rim) can pivot out.
    Without a yaw no move names the wrist and the wire is today's, byte for byte.
    """
    if carry_yaw not in CARRY_YAWS:
        raise ValueError(f"carry_yaw must be one of {CARRY_YAWS}, got {carry_yaw!r}")
    tx, ty, _ = target
    bx, by, bz = bin_xyz
    back = None if yaw is None else home_yaw
    late = carry_yaw == "grip"
    return (
        Move("rise", "move", z=h.travel_z, speed=speed),
        Move("approach", "move", tx, ty, h.approach_z, speed, a=yaw),
        Move("open", "grip", close=False),
        Move("descend", "move", tx, ty, h.pick_z, slow, a=yaw),
        Move("grip", "grip", close=True),
        Move("lift", "move", tx, ty, h.lift_z, slow, a=yaw),
        Move("carry", "move", bx, by, max(h.lift_z, bz), speed, a=yaw if late else back),
        Move("lower", "move", bx, by, bz, slow),
        Move("release", "grip", close=False),
        Move("clear", "move", bx, by, max(h.lift_z, bz), slow, a=back if late else None),
        Move("settle", "wait"),
    )


def release_moves(bin_xyz, h: Heights, speed: float, slow: float) -> tuple[Move, ...]:
    """The place half of a pick, from wherever the arm is: over the bin at travel height, down,
    open, clear. A resume runs it first where a pick of unknown outcome had closed the jaws and
    not opened them again: whatever they may hold goes where that pick was taking it, and jaws
    that hold nothing open over a bin, which moves nothing."""
    bx, by, bz = bin_xyz
    return (
        Move("rise", "move", z=h.travel_z, speed=speed),
        Move("carry", "move", bx, by, h.travel_z, speed),
        Move("lower", "move", bx, by, bz, slow),
        Move("release", "grip", close=False),
        Move("clear", "move", bx, by, max(h.lift_z, bz), slow),
        Move("settle", "wait"),
    )


def speeds(speed: float, speed_cap: float, slow_share: float) -> tuple[float, float]:
    """A pick's travel speed (the asked one, capped) and its slow speed near parts and bins."""
    speed = min(float(speed), float(speed_cap))
    return speed, speed * slow_share


def jaws_pick(unknown: Mapping, h: Heights, speed: float, speed_cap: float,
              slow_share: float) -> Pick:
    """The pick that empties the jaws a pick of unknown outcome may have closed on its part
    (`journal.unknown_picks`): `release_moves` to that pick's bin, as `<pick>-jaws`."""
    speed, slow = speeds(speed, speed_cap, slow_share)
    b = tuple(float(v) for v in unknown["bin"])
    src = tuple(float(v) for v in unknown.get("source_cm") or (0.0, 0.0))
    return Pick(f"{unknown['pick']}-jaws", unknown.get("label") or "?", src, b, b,
                release_moves(b, h, speed, slow))


def plan(
    detections: Sequence[Mapping],
    transform: Transform,
    bins: Mapping[str, Sequence[float]],
    heights: Heights,
    speed: float,
    speed_cap: float,
    slow_share: float = 0.5,
    min_score: float = 0.0,
    orient: bool = True,
    wrist: Sequence[float] | None = None,
    home_yaw: float = 0.0,
    carry_yaw: str = "home",
) -> tuple[list[Pick], list[str]]:
    """Picks for the detections with a bin, in a stable order; and why any were skipped.

    With `orient` and a wrist (`wrist`: its yaw range in degrees, the arm's `limits.a`) a
    detection with an `angle_deg` is gripped across its body (`grasp_yaw`); one without (an
    old JSONL), `orient=False` or an arm without a wrist gets today's fixed yaw. `carry_yaw`
    (`arm.carry_yaw`) says when the wrist turns back (`pick_moves`).

    A detection labelled OTHER (rejected as neither class) has no bin unless `bins` gives it one,
    so it stays on the table. Picks go highest score first (the surest parts before a nudge can
    move the doubtful ones), ties by x then y, so that the order (and so the pick ids) does not
    depend on the detector's output order; a resumed job must recognise its own picks.
    """
    speed, slow = speeds(speed, speed_cap, slow_share)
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
        ang = d.get("angle_deg")
        yaw = (grasp_yaw(float(ang), transform, wrist, home_yaw)
               if orient and wrist is not None and ang is not None else None)
        todo.append((tuple(float(v) for v in d["center_cm"]), lab, round(score, 6), yaw))
    todo.sort(key=lambda t: (-t[2], round(t[0][0], 3), round(t[0][1], 3), t[1]))
    picks = []
    for k, (c, lab, _, yaw) in enumerate(todo):
        tx, ty = transform.apply(c)
        target = (tx, ty, heights.pick_z)
        b = tuple(float(v) for v in bins[lab])
        moves = pick_moves(target, b, heights, speed, slow, yaw, home_yaw, carry_yaw)
        picks.append(Pick(f"p{k:03d}", lab, c, target, b, moves, yaw))
    return picks, skipped


def job_id(image: str, picks: Sequence[Pick]) -> str:
    """A stable name for a job: the same frame and plan give the same id (what resume keys on)."""
    blob = json.dumps([image, [p.summary() for p in picks]], sort_keys=True, default=list)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]
