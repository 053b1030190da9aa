"""The simulated arm's physical world: position, motion time, gripper, limits and objects.

Objects lie at their true positions in arm coordinates; closing the gripper low enough within
`grip_radius` of an object's centre takes the nearest such object; opening drops what is held,
into a bin when within `bin_radius` of one. Motion is modelled by its duration only: a move's
target becomes the position at once and `busy_until` says when the motion would have ended.
The wrist yaw (grbl `A`, acl `R`) is kept and checked against `a_limits`; this point world's
grasp ignores it, but every grip event and the object gripped record it (`yaw`), so a test can
see the yaw each pick was made with.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from pickplace.atomic import write_file

# The settings a World is made with (arm/sim/settings.py world_settings), in its state file too.
SETTINGS = ("limits", "reach", "home", "bin_radius", "grip_radius", "grip_z_tol", "time_scale",
            "homing_s", "max_feed", "a_limits")
# What the physics world keeps per object (the point world's scenes never carry them).
PHYSICS_KEYS = ("shape", "quat", "body_yaw", "rest", "disturbed")


@dataclass
class World:
    # The settings (arm/sim/settings.py `world_settings`: the arm=sim config's, no defaults here)
    limits: tuple[float, float, float, float, float, float]
    reach: tuple[float, float] | None
    home: tuple[float, float, float]
    bin_radius: float
    grip_radius: float
    grip_z_tol: float
    time_scale: float
    homing_s: float
    max_feed: float
    a_limits: tuple[float, float] | None  # wrist yaw range; None: any yaw is taken
    # The state
    objects: list[dict] = field(default_factory=list)
    bins: dict = field(default_factory=dict)
    pos: list[float] = field(default_factory=list)  # starts at home (__post_init__)
    yaw: float = 0.0  # the wrist's yaw, degrees (homing leaves it at 0)
    closed: bool = False
    homed: bool = False
    alarm: str | None = None
    busy_until: float = 0.0
    commands: list[dict] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.pos = self.pos or list(self.home)

    def outside(self, x: float, y: float, z: float) -> str | None:
        x0, x1, y0, y1, z0, z1 = self.limits
        for n, v, lo, hi in (("x", x, x0, x1), ("y", y, y0, y1), ("z", z, z0, z1)):
            if not (lo <= v <= hi):
                return f"{n}={v:.2f} outside [{lo}, {hi}]"
        if self.reach is not None:
            r = math.hypot(x, y)
            if not (self.reach[0] <= r <= self.reach[1]):
                return f"r={r:.2f} outside {list(self.reach)}"
        return None

    def start(self) -> None:
        """Called once the scene is loaded; this world has nothing to build."""

    def target(self, x, y, z, a=None) -> tuple[list[float], float, str | None]:
        """(target xyz, yaw, None), or an error text when it would leave the limits."""
        tgt = [self.pos[i] if v is None else float(v) for i, v in enumerate((x, y, z))]
        bad = self.outside(*tgt)
        if bad:
            return tgt, self.yaw, bad
        if a is not None:
            lo, hi = self.a_limits if self.a_limits is not None else (-math.inf, math.inf)
            if not (lo <= float(a) <= hi):
                return tgt, self.yaw, f"a={float(a):.2f} outside [{lo}, {hi}]"
            return tgt, float(a), None
        return tgt, self.yaw, None

    def timed(self, tgt: list[float], feed: float | None) -> float:
        """Book the motion's duration (`busy_until`); the simulated seconds it takes."""
        feed = min(float(feed or self.max_feed), self.max_feed)
        dur = math.dist(self.pos, tgt) / max(feed, 1e-9) * 60
        self.busy_until = max(time.monotonic(), self.busy_until) + dur * self.time_scale
        return dur

    def move(self, x, y, z, feed: float | None, a: float | None = None) -> str | None:
        """Queue a move (None keeps an axis); an error text if it would leave the limits."""
        tgt, yaw, bad = self.target(x, y, z, a)
        if bad:
            return bad
        self.timed(tgt, feed)
        self.pos, self.yaw = tgt, yaw
        return None

    def advance(self, budget_s: float = 0.02) -> None:
        """Carry out queued motion (this world's moves take effect at once)."""

    def caught_up(self) -> bool:
        """No queued motion left: a grip, a dwell or homing may go ahead."""
        return True

    def finish(self) -> None:
        """Carry out all queued motion."""

    def abort(self) -> None:
        """Drop queued motion (a reset or an abort stops the arm where it is)."""

    def where_now(self) -> list[float]:
        """The tool point now (this world's moves are done the moment they are queued)."""
        return list(self.pos)

    def idle_at(self) -> float:
        return max(self.busy_until, time.monotonic())

    def grip(self, close: bool) -> None:
        x, y, z = self.pos
        if close and not self.closed:
            # the jaws close on the one object nearest their centre; a touching neighbour stays
            near = [(math.hypot(o["xyz"][0] - x, o["xyz"][1] - y), k)
                    for k, o in enumerate(self.objects)
                    if o["where"] == "table" and abs(o["xyz"][2] - z) <= self.grip_z_tol]
            near = [t for t in near if t[0] <= self.grip_radius]
            if near:
                o = self.objects[min(near)[1]]
                o["where"] = "gripper"
                o["yaw"] = self.yaw
                self.events.append({"t": time.time(), "grip": o["id"], "yaw": self.yaw})
        if not close and self.closed:
            for o in self.objects:
                if o["where"] != "gripper":
                    continue
                o["xyz"] = [x, y, o["xyz"][2]]
                o["where"] = "table"
                for lab, b in self.bins.items():
                    if math.hypot(b[0] - x, b[1] - y) <= self.bin_radius:
                        o["where"] = f"bin:{lab}"
                self.events.append({"t": time.time(), "drop": o["id"], "where": o["where"]})
        self.closed = close

    def do_home(self) -> None:
        self.pos = list(self.home)
        self.yaw = 0.0
        self.homed, self.alarm = True, None

    def state(self) -> dict:
        bins: dict = {}
        for o in self.objects:
            bins[o["where"]] = bins.get(o["where"], 0) + 1
        return {
            "position": self.pos, "yaw": self.yaw, "gripper": "closed" if self.closed else "open",
            "homed": self.homed, "alarm": self.alarm, "counts": bins,
            "objects": self.objects, "bins": self.bins, "commands": self.commands,
            "events": self.events,
            "settings": {k: getattr(self, k) for k in SETTINGS},
        }


def load_scene(path: str | Path, world: World) -> None:
    """Objects and bins from a scene JSON ({"objects": [{id,label,xyz}], "bins": {...}})."""
    d = json.loads(Path(path).read_text())
    world.objects = [
        {"id": str(o["id"]), "label": o.get("label"), "xyz": [float(v) for v in o["xyz"]],
         "where": o.get("where", "table"), **({"yaw": o["yaw"]} if "yaw" in o else {}),
         **{k: o[k] for k in PHYSICS_KEYS if k in o}}
        for o in d.get("objects", [])
    ]
    world.bins = {k: [float(v) for v in b] for k, b in d.get("bins", {}).items()}
    for k in ("bin_radius", "grip_radius", "grip_z_tol"):
        if k in d:
            setattr(world, k, float(d[k]))
    if "position" in d:  # a previous state file: the world persists, the controller restarts
        world.pos = [float(v) for v in d["position"]]
        world.yaw = float(d.get("yaw", 0.0))
        world.closed = d.get("gripper") == "closed"
        world.commands = list(d.get("commands", []))
        world.events = list(d.get("events", []))
        for k, v in (d.get("physics") or {}).items():  # the physics world's running totals
            if k in ("sim_s", "steps", "pads") and hasattr(world, k):
                setattr(world, k, v)


def save_state(path: str | Path, world: World) -> None:
    """Rewrite the state file whole (a reader never sees half of it); its folder is made."""
    write_file(path, json.dumps(world.state()).encode())
