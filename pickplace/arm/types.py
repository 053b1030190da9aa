"""The steps of a pick, shared by the planner, the limits check, the protocols and the runner.

Kept apart from the planner so that the floors below it (protocols, limits, runner) need not
import the planning code to speak of a move.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Move:
    """One step of a pick: a move to a (partial) position, or a gripper action, or a wait."""

    name: str
    kind: str  # "move" | "grip" | "wait"
    x: float | None = None
    y: float | None = None
    z: float | None = None
    speed: float | None = None  # arm units per minute
    close: bool | None = None  # for "grip"
    # Wrist yaw in degrees (arm frame, from +x towards +y: the direction the jaws close along);
    # None keeps the wrist where it is, which is all a pick without an orientation ever sends.
    a: float | None = None


@dataclass(frozen=True)
class Pick:
    id: str
    label: str
    source_cm: tuple[float, float]
    target: tuple[float, float, float]
    bin: tuple[float, float, float]
    moves: tuple[Move, ...] = field(default_factory=tuple)
    yaw: float | None = None  # the grasp's wrist yaw (degrees), None: today's fixed yaw

    def summary(self) -> dict:
        s = {"id": self.id, "label": self.label, "source_cm": list(self.source_cm),
             "target": list(self.target), "bin": list(self.bin)}
        # only when oriented: an unoriented plan keeps today's job id, so a journal resumes
        if self.yaw is not None:
            s["yaw"] = self.yaw
        return s
