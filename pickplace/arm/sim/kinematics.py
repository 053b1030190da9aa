"""The physics cell's arm: a UFactory xArm 6 (pybullet_data's URDF) posed by inverse kinematics.

Every commanded tool point is solved for the six joints with the tool pointing straight down at
the commanded yaw; a point the solver cannot reach within `tol_mm` (or only outside a joint's
limits) is refused like a soft limit, before anything moves. The arm lives in its own pybullet
client in metres: its URDF's inertias lose symmetry when scaled to the cell's millimetres, and
only its kinematics matter here (the gripper that touches the parts is a body of the cell).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

URDF = "xarm/xarm6_robot.urdf"
JOINTS = (1, 2, 3, 4, 5, 6)  # joint 0 fixes the base to the world
FLANGE = 6  # link 6: the tool flange


@dataclass(frozen=True)
class Pose:
    """A solution: joint angles (rad) and how far the flange ended from where it should be."""

    q: tuple[float, ...]
    err_mm: float
    err_deg: float


class Arm:
    """xArm 6 kinematics; `base_mm` is where its base axis stands in the cell's frame and
    `tool_mm` the flange to the tool point (configs/arm/sim.yaml's physics.arm_base, tool_mm)."""

    def __init__(self, base_mm: tuple[float, float], tool_mm: float, tol_mm: float = 0.5,
                 tol_deg: float = 0.5):
        import pybullet
        import pybullet_data
        from pybullet_utils.bullet_client import BulletClient

        self.p = BulletClient(connection_mode=pybullet.DIRECT)
        self.id = self.p.loadURDF(f"{pybullet_data.getDataPath()}/{URDF}", useFixedBase=True)
        info = [self.p.getJointInfo(self.id, j) for j in JOINTS]
        self.lo = np.array([i[8] for i in info])
        self.hi = np.array([i[9] for i in info])
        self.base, self.tool = (float(base_mm[0]), float(base_mm[1])), float(tool_mm) / 1000
        self.tol_mm, self.tol_deg = tol_mm, tol_deg
        self.q = np.array(self.seed(0.0, 200.0))

    def seed(self, x: float, y: float) -> list[float]:
        """Elbow up, turned towards the point: the DLS solver then stays in one branch."""
        return [math.atan2(y - self.base[1], x - self.base[0]), -0.3, -1.2, 0.0, 1.5, 0.0]

    def solve(self, x: float, y: float, z: float, yaw_deg: float) -> Pose:
        """Joints that put the tool tip at (x, y, z) mm pointing down, turned by yaw_deg."""
        p = self.p
        orn = p.getQuaternionFromEuler([math.pi, 0.0, math.radians(yaw_deg)])
        tgt = [(x - self.base[0]) / 1000, (y - self.base[1]) / 1000, z / 1000 + self.tool]
        for j, v in zip(JOINTS, self.seed(x, y), strict=True):
            p.resetJointState(self.id, j, v)
        q = np.zeros(6)
        err = ang = math.inf
        for _ in range(30):  # pybullet's DLS from the last pose, clamped into the limits
            q = np.clip(p.calculateInverseKinematics(self.id, FLANGE, tgt, orn,
                                                     maxNumIterations=100,
                                                     residualThreshold=1e-6), self.lo, self.hi)
            for j, v in zip(JOINTS, q, strict=True):
                p.resetJointState(self.id, j, float(v))
            s = p.getLinkState(self.id, FLANGE, computeForwardKinematics=True)
            err = 1000 * math.dist(s[4], tgt)
            d = p.getDifferenceQuaternion(s[5], orn)
            ang = 2 * math.degrees(math.acos(min(1.0, abs(d[3]))))
            if err < 0.05 and ang < 0.05:
                break
        return Pose(tuple(float(v) for v in q), err, ang)

    def reach(self, x: float, y: float, z: float, yaw_deg: float) -> str | None:
        """None when the point is reachable (the pose is kept), else why not."""
        pose = self.solve(x, y, z, yaw_deg)
        if pose.err_mm > self.tol_mm or pose.err_deg > self.tol_deg:
            return (f"out of the arm's reach: inverse kinematics ends {pose.err_mm:.1f} mm / "
                    f"{pose.err_deg:.1f} deg from ({x:.1f}, {y:.1f}, {z:.1f}) yaw {yaw_deg:.1f}")
        self.q = np.array(pose.q)
        return None
