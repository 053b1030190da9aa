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


@dataclass(frozen=True)
class Pick:
    id: str
    label: str
    source_cm: tuple[float, float]
    target: tuple[float, float, float]
    bin: tuple[float, float, float]
    moves: tuple[Move, ...] = field(default_factory=tuple)

    def summary(self) -> dict:
        return {"id": self.id, "label": self.label, "source_cm": list(self.source_cm),
                "target": list(self.target), "bin": list(self.bin)}
