"""The physics cell's bodies, in millimetres: the table, the bins and every part at its real size.

A part is one rigid compound: its body (a cylinder for resistors, diodes and cans, a disc for a
ceramic capacitor, a flat block for a TO-92) plus its leads as thin rods at the body's centre
height, as the generator draws them (straight, out of the end or side the kind has them). Sizes
come from the scene (`shape`: kind, length, width, lead, lead_w in mm); a scene without them
gets the nominal part of its label.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

# Nominal sizes (mm) for a scene that gives none: a 1/4 W resistor and a 6.3 mm can standing.
NOMINAL = {
    "RES": {"kind": "resistor", "length": 6.5, "width": 2.5, "lead": 8.0, "lead_w": 0.5},
    "CAP": {"kind": "electrolytic_standing", "length": 6.3, "width": 6.3, "lead": 0.0,
            "lead_w": 0.5},
}
# kg/mm^3: ten times epoxy or ceramic (1.5 g/cm^3): with real masses the pads outweigh a part
# 200 times and the solver lets them squeeze through it; friction holds the same either way.
DENSITY = 1.5e-5
CAN_HEIGHT = 1.7  # a standing can is this many diameters tall (5 x 11 mm, 6.3 x 11 mm)
DISC_T = 2.5  # mm: a ceramic disc's thickness
TO92_T = 3.0  # mm: a TO-92 lying on its flat side


def shape_of(obj: Mapping) -> dict:
    """The object's size in mm, its own or its label's nominal one."""
    s = obj.get("shape") or NOMINAL.get(str(obj.get("label")), NOMINAL["RES"])
    return {k: (float(v) if k != "kind" else str(v)) for k, v in s.items()}


def rest_height(s: Mapping) -> float:
    """Height of the body's centre above the table when it lies as drawn."""
    kind = s["kind"]
    if kind == "electrolytic_standing":
        return CAN_HEIGHT * s["width"] / 2
    if kind == "ceramic":
        return DISC_T / 2
    if kind == "transistor":
        return TO92_T / 2
    return s["width"] / 2  # a lying cylinder


def _leads(s: Mapping, z: float) -> list[tuple[tuple, tuple]]:
    """(half extents, centre) of each lead rod in the part's frame (x along the body)."""
    n, half = s["lead"], s["length"] / 2
    w = s["lead_w"] / 2
    if n <= 0:
        return []
    kind = s["kind"]
    if kind in ("resistor", "diode"):  # axial: one out of each end
        return [((n / 2, w, w), (sg * (half + n / 2), 0.0, z)) for sg in (-1, 1)]
    gap = {"electrolytic_lying": 0.45, "ceramic": 0.35, "transistor": 0.6}.get(kind)
    if gap is None:
        return []  # a standing can stands on its leads: they hide underneath
    ys = (-1, 0, 1) if kind == "transistor" else (-1, 1)
    x0 = -0.8 * half if kind == "ceramic" else -half
    return [((n / 2, w, w), (x0 - n / 2, g * gap * s["width"] / 2, z)) for g in ys]


def make_part(p, obj: Mapping, friction: float, rolling: float) -> int:
    """Create the part's body at its pose (`xyz`, `body_yaw` deg or `quat`); its body id."""
    s = shape_of(obj)
    kind, L, W = s["kind"], s["length"], s["width"]
    lying = p.getQuaternionFromEuler([0.0, math.pi / 2, 0.0])  # a cylinder's axis along x
    up = (0.0, 0.0, 0.0, 1.0)
    if kind == "electrolytic_standing":
        body = dict(shapeType=p.GEOM_CYLINDER, radius=W / 2, height=CAN_HEIGHT * W, orn=up)
        vol = math.pi * (W / 2) ** 2 * CAN_HEIGHT * W
    elif kind == "ceramic":
        body = dict(shapeType=p.GEOM_CYLINDER, radius=min(L, W) / 2, height=DISC_T, orn=up)
        vol = math.pi * (min(L, W) / 2) ** 2 * DISC_T
    elif kind == "transistor":
        body = dict(shapeType=p.GEOM_BOX, halfExtents=[L / 2, W / 2, TO92_T / 2], orn=up)
        vol = L * W * TO92_T
    else:  # resistor, diode, electrolytic lying
        body = dict(shapeType=p.GEOM_CYLINDER, radius=W / 2, height=L, orn=lying)
        vol = math.pi * (W / 2) ** 2 * L
    types, radii, halves, lengths, pos, orns = [], [], [], [], [], []
    orn = body.pop("orn")
    types.append(body["shapeType"])
    radii.append(body.get("radius", 0.0))
    halves.append(body.get("halfExtents", [0.0, 0.0, 0.0]))
    lengths.append(body.get("height", 0.0))
    pos.append([0.0, 0.0, 0.0])
    orns.append(orn)
    for he, c in _leads(s, 0.0):  # leads at the body's centre height, as drawn
        types.append(p.GEOM_BOX)
        radii.append(0.0)
        halves.append(list(he))
        lengths.append(0.0)
        pos.append(list(c))
        orns.append(up)
        vol += 8 * he[0] * he[1] * he[2]
    col = p.createCollisionShapeArray(shapeTypes=types, radii=radii, halfExtents=halves,
                                      lengths=lengths, collisionFramePositions=pos,
                                      collisionFrameOrientations=orns)
    x, y, z = (float(v) for v in obj["xyz"])
    q = obj.get("quat") or p.getQuaternionFromEuler(
        [0.0, 0.0, math.radians(float(obj.get("body_yaw", 0.0)))])
    bid = p.createMultiBody(baseMass=DENSITY * vol, baseCollisionShapeIndex=col,
                            basePosition=[x, y, z], baseOrientation=q)
    p.changeDynamics(bid, -1, lateralFriction=friction, rollingFriction=rolling,
                     spinningFriction=rolling, linearDamping=0.05, angularDamping=0.05,
                     activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING)
    return bid


def make_table(p, friction: float) -> int:
    """A table whose top is z = 0, far larger than anything the arm reaches."""
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[800.0, 800.0, 10.0])
    tid = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col, basePosition=[0, 0, -10])
    p.changeDynamics(tid, -1, lateralFriction=friction)
    return tid


def make_bin(p, xy, half: float, wall: float = 15.0, t: float = 2.0) -> int:
    """An open square tray on the table, `half` mm from its centre to each inner wall."""
    h, o = wall / 2, half + t / 2
    halves = [[t / 2, half + t, h], [t / 2, half + t, h], [half + t, t / 2, h],
              [half + t, t / 2, h]]
    pos = [[-o, 0, h], [o, 0, h], [0, -o, h], [0, o, h]]
    col = p.createCollisionShapeArray(shapeTypes=[p.GEOM_BOX] * 4, halfExtents=halves,
                                      collisionFramePositions=pos)
    return p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col,
                             basePosition=[float(xy[0]), float(xy[1]), 0.0])
