"""Every target checked before anything is sent: a job off the limits is rejected, never clamped."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from pickplace.arm.types import Move, Pick


class LimitError(ValueError):
    """A planned target lies outside the workspace box or the arm's reach; names pick and axis."""


@dataclass(frozen=True)
class Limits:
    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]
    reach: tuple[float, float] | None = None  # (min, max) horizontal radius from the base axis
    speed_cap: float = math.inf
    a: tuple[float, float] | None = None  # wrist yaw range, degrees; None: the arm has no wrist

    def problem(self, m: Move, at: tuple[float, float, float] | None) -> str | None:
        """Why a move (reached from `at`, for partial moves) is not allowed, or None."""
        if m.kind != "move":
            return None
        if m.speed is not None and not (0 < m.speed <= self.speed_cap):
            return f"speed {m.speed} outside (0, {self.speed_cap}]"
        if m.a is not None:
            # a yaw for an arm without a wrist is refused, not dropped: the grasp would differ
            if self.a is None:
                return f"a={m.a:.2f}: the arm has no wrist axis (limits.a is null)"
            if not (self.a[0] <= m.a <= self.a[1]):  # NaN fails too
                return f"a={m.a:.2f} outside [{self.a[0]}, {self.a[1]}]"
        pos = [m.x, m.y, m.z]
        for i, (name, (lo, hi)) in enumerate(zip("xyz", (self.x, self.y, self.z), strict=True)):
            v = pos[i]
            if v is None:
                if at is None:
                    continue
                v = at[i]
            # written so that NaN fails: a comparison with NaN is False
            if not (lo <= v <= hi):
                return f"{name}={v:.2f} outside [{lo}, {hi}]"
        if self.reach is not None:
            x = m.x if m.x is not None else (at[0] if at else None)
            y = m.y if m.y is not None else (at[1] if at else None)
            if x is not None and y is not None:
                r = math.hypot(x, y)
                if not (self.reach[0] <= r <= self.reach[1]):
                    return f"reach r={r:.2f} at x={x:.2f} y={y:.2f} outside {list(self.reach)}"
        return None


def check_point(limits: Limits, name: str, xyz: Sequence[float]) -> None:
    p = limits.problem(Move(name, "move", *xyz), None)
    if p:
        raise LimitError(f"{name}: {p}")


def check(picks: Iterable[Pick], limits: Limits, home: Sequence[float] | None = None) -> None:
    """Raise LimitError at the first move of any pick outside the limits (whole job rejected)."""
    at = tuple(home) if home is not None else None
    if at is not None:
        check_point(limits, "home", at)
    for p in picks:
        for m in p.moves:
            prob = limits.problem(m, at)
            if prob:
                raise LimitError(
                    f"pick {p.id} ({p.label} at {p.source_cm[0]:.2f},{p.source_cm[1]:.2f} cm), "
                    f"move '{m.name}': {prob}; job rejected, nothing sent"
                )
            if m.kind == "move":
                at = tuple(v if v is not None else (at[i] if at else None)
                           for i, v in enumerate((m.x, m.y, m.z)))


def check_layout(limits: Limits, home: Sequence[float], bins: Mapping[str, Sequence[float]],
                 home_yaw: float = 0.0) -> None:
    """The cell's fixed points inside the limits, before anything opens: every job goes home and
    to the bins, and every place turns the wrist back to `home_yaw`, so one of them out of range
    means no job could run."""
    check_point(limits, "arm.home", home)
    for lab, b in bins.items():
        check_point(limits, f"arm.bins.{lab}", b)
    if limits.a is not None and not (limits.a[0] <= home_yaw <= limits.a[1]):
        raise LimitError(f"arm.home_yaw={home_yaw} outside arm.limits.a={list(limits.a)}")
