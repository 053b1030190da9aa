"""A move's speed profile, as a motion controller plans it: accelerate, cruise, brake.

A part held by friction feels the acceleration, so the physics world cannot jump a carriage to
full speed in one step (that shakes any grasp loose). Pure functions over numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable


def profile(d: float, v: float, accel: float, min_s: float = 0.0
            ) -> tuple[float, Callable[[float], float]]:
    """(duration, share): a trapezoid over `d` mm at up to `v` mm/s, `accel` mm/s^2.

    `share(t)` is the part of the way done `t` seconds in, 0 to 1. A move that does not reach
    `v` is a triangle. `min_s` is the shortest it may take (a wrist turn that lasts longer
    than the travel, or a turn in place: then the share simply runs linearly).
    """
    if d <= 0 or v <= 0:
        total = max(min_s, 1e-9)
        return total, lambda t: min(1.0, max(0.0, t / total))
    t_acc = v / accel
    if d < v * t_acc:  # too short to reach full speed: accelerate, then brake at once
        t_acc = math.sqrt(d / accel)
        v = accel * t_acc
    total = 2 * t_acc + (d - v * t_acc) / v
    if total < min_s:  # something else (the wrist) takes longer: the same shape, stretched
        k = total / min_s
        _, s = profile(d, v, accel)
        return min_s, lambda t: s(t * k)

    def share(t: float) -> float:
        if t <= 0:
            return 0.0
        if t >= total:
            return 1.0
        if t < t_acc:
            return 0.5 * accel * t * t / d
        if t > total - t_acc:
            return 1.0 - 0.5 * accel * (total - t) ** 2 / d
        return (0.5 * accel * t_acc**2 + v * (t - t_acc)) / d

    return total, share
