"""The physics cell's parallel gripper: two pads on a carriage that follows the arm's tool point.

The carriage is one multibody fixed to the world by three slides and a turn (x, y, z, yaw), so
the tool point goes exactly where the arm's inverse kinematics put the flange and a held part
rides on real contacts: the pads squeeze with a limited force and the part stays only as long as
friction holds it. The pads close along the yaw direction (yaw 0: along +x), which is what the
planner means by a yaw across the body. The tool point is `tip_mm` above the pads' lower ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

X, Y, Z, YAW, PAD_A, PAD_B = range(6)
GEAR = -1.0  # pybullet's gear ratio that makes both pads travel alike (their axes are opposed)


@dataclass(frozen=True)
class Jaws:
    """Sizes (mm) and forces (N) of the gripper: arm.sim.physics.jaws (configs/arm/sim.yaml)."""

    opening: float  # between the pads when open
    pad_w: float  # across the closing direction
    pad_t: float  # along it
    pad_h: float  # how far the pads reach down
    tip: float  # the tool point's height above the pads' lower ends
    squeeze: float  # each pad's closing force
    close_speed: float  # mm/s
    friction: float  # pad rubber on a part
    press: float  # how hard the tool pushes down on what it lands on (a sprung tool)
    torsion: float  # mm: the pads' contact patch resists a part turning about the grip


class Gripper:
    """Create the carriage at `xyz`, yaw; move it (`drive`, `place`) and close or open it."""

    def __init__(self, p, jaws: Jaws, xyz, yaw_deg: float):
        self.p, self.j = p, jaws
        g = jaws.opening / 2 + jaws.pad_t / 2
        zc = jaws.pad_h / 2 - jaws.tip
        pad = [jaws.pad_t / 2, jaws.pad_w / 2, jaws.pad_h / 2]
        pad_a, pad_b = (p.createCollisionShape(p.GEOM_BOX, halfExtents=pad,
                                               collisionFramePosition=[sg * g, 0, zc])
                        for sg in (-1, 1))
        palm = p.createCollisionShape(p.GEOM_BOX, halfExtents=[g + jaws.pad_t, jaws.pad_w, 4.0],
                                      collisionFramePosition=[0, 0, jaws.pad_h - jaws.tip + 4.0])
        self.id = p.createMultiBody(
            baseMass=0.0, basePosition=[0, 0, 0],
            linkMasses=[0.01, 0.01, 0.01, 0.01, 0.002, 0.002],
            linkCollisionShapeIndices=[-1, -1, -1, palm, pad_a, pad_b],
            linkVisualShapeIndices=[-1] * 6,
            linkPositions=[[0, 0, 0]] * 6, linkOrientations=[[0, 0, 0, 1]] * 6,
            linkInertialFramePositions=[[0, 0, 0]] * 6,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 6,
            linkParentIndices=[0, 1, 2, 3, 4, 4],
            linkJointTypes=[p.JOINT_PRISMATIC] * 3 + [p.JOINT_REVOLUTE] + [p.JOINT_PRISMATIC] * 2,
            linkJointAxis=[[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [1, 0, 0], [-1, 0, 0]],
        )
        for link in (PAD_A, PAD_B):
            p.changeDynamics(self.id, link, lateralFriction=jaws.friction,
                             spinningFriction=jaws.torsion, jointLowerLimit=0.0,
                             jointUpperLimit=jaws.opening / 2)  # a pad cannot open further
        p.setCollisionFilterPair(self.id, self.id, PAD_A, PAD_B, 0)
        # the jaws are geared together, as a parallel gripper's rack and pinion are: a part
        # squeezed between two free force-limited pads would drift with them along the grip
        gear = p.createConstraint(self.id, PAD_A, self.id, PAD_B, p.JOINT_GEAR, [1, 0, 0],
                                  [0, 0, 0], [0, 0, 0])
        p.changeConstraint(gear, gearRatio=GEAR, maxForce=1e4, erp=0.2)
        self.closing = False
        self.place(xyz, yaw_deg)
        self.hold_pads(0.0)

    def place(self, xyz, yaw_deg: float) -> None:
        """Put the carriage there at once (a free move high above the parts)."""
        for jt, v in zip((X, Y, Z, YAW), (*xyz, math.radians(yaw_deg)), strict=True):
            self.p.resetJointState(self.id, jt, float(v), 0.0)
        self.drive(xyz, yaw_deg)

    def drive(self, xyz, yaw_deg: float) -> None:
        """Servo the carriage towards this point for the next step (stiff, force-limited)."""
        self.p.setJointMotorControlArray(
            self.id, [X, Y, Z, YAW], self.p.POSITION_CONTROL,
            targetPositions=[*map(float, xyz), math.radians(yaw_deg)],
            forces=[2e5, 2e5, self.j.press * 1000.0, 2e6], positionGains=[0.4] * 4)

    def hold_pads(self, travel: float) -> None:
        """Open (0) or close: each pad pushes towards the centre with the squeeze force."""
        self.closing = travel > 0
        limit = self.j.squeeze * 1000.0  # N -> kg mm / s^2, the cell's unit of force
        for pad in (PAD_A, PAD_B):
            self.p.setJointMotorControl2(self.id, pad, self.p.POSITION_CONTROL,
                                         targetPosition=travel, force=limit,
                                         maxVelocity=self.j.close_speed)

    def close(self, at: float | None = None) -> None:
        """Close; `at` puts the pads at that travel first (jaws that were closed already)."""
        if at is not None:
            for pad in (PAD_A, PAD_B):
                self.p.resetJointState(self.id, pad, float(at), 0.0)
        self.hold_pads(self.j.opening / 2)

    def travel(self) -> float:
        """How far each pad has moved in from open, mm."""
        return round(self.p.getJointState(self.id, PAD_A)[0], 4)

    def open(self) -> None:
        self.hold_pads(0.0)

    def gap(self) -> float:
        """Distance between the pads now, mm."""
        a = self.p.getJointState(self.id, PAD_A)[0]
        b = self.p.getJointState(self.id, PAD_B)[0]
        return self.j.opening - a - b

    def tool(self) -> tuple[float, float, float]:
        return tuple(self.p.getJointState(self.id, jt)[0] for jt in (X, Y, Z))

    def between(self) -> set[int]:
        """Bodies both pads squeeze (pushing along the closing direction): what the jaws hold.

        A pad that sits on top of a part touches it too, but pushes down, not across.
        """
        yaw = self.p.getJointState(self.id, YAW)[0]
        ax = (math.cos(yaw), math.sin(yaw))

        def squeezed(pad: int) -> set[int]:
            return {c[2] for c in self.p.getContactPoints(bodyA=self.id, linkIndexA=pad)
                    if abs(c[7][0] * ax[0] + c[7][1] * ax[1]) > 0.5}
        return squeezed(PAD_A) & squeezed(PAD_B) - {self.id}
