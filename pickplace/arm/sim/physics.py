"""The simulated controller's physical world (`arm.world=physics`): pybullet behind the same wire.

The controller process still parses grbl or acl exactly as for the point world; only what a
move and a grip do changes. A move is checked against the limits, then solved by the xArm 6's
inverse kinematics at its end points and along the way (out of reach: refused like a soft
limit), then carried out: the gripper's carriage is servoed along the straight line at the
commanded feed while pybullet steps the table, the bins and every part, so a pad that comes
down on a neighbour pushes it and a part slides or rolls as it is hit. A free move high above
everything (nothing held, both ends above `clear_z`) is a jump, which saves the steps. Closing
squeezes whatever lies between the pads; a part is held only while friction holds it, so it
can slip on the lift or the carry. Opening drops it: where it comes to rest (in a bin's tray,
or back on the table) is where the state file says it is. Time is the commanded feed's, as in
the point world; `physics.sim_s` adds up the seconds pybullet simulated.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field

from pickplace.arm.sim import bodies
from pickplace.arm.sim.gripper import YAW, Gripper, Jaws
from pickplace.arm.sim.kinematics import Arm
from pickplace.arm.sim.motion import profile
from pickplace.arm.sim.world import World

SLICE = 48  # physics steps between looks at the serial line (0.1 s simulated at 480 Hz)
Path = Callable[[float], tuple[list[float], float]]  # share of a move -> (tool xyz, yaw)

@dataclass
class PhysicsWorld(World):
    # arm.sim.physics, every key (arm/sim/settings.py physics_settings: no defaults here)
    physics: dict = field(default_factory=dict)
    sim_s: float = 0.0
    steps: int = 0
    pads: float | None = None  # the pads' travel when the state was written (jaws closed)

    def start(self) -> None:
        with quiet():  # pybullet's C code prints banners on stdout: the PTY line must come first
            self._start()

    def _start(self) -> None:
        import pybullet
        from pybullet_utils.bullet_client import BulletClient

        self.cfg = {k: v for k, v in self.physics.items() if k != "jaws"}
        self.p = p = BulletClient(connection_mode=pybullet.DIRECT)
        p.setGravity(0, 0, -9810.0)  # mm/s^2: the cell's unit of length is the millimetre
        p.setPhysicsEngineParameter(fixedTimeStep=1.0 / self.cfg["hz"],
                                    numSolverIterations=int(self.cfg["iters"]))
        bodies.make_table(p, self.cfg["table_friction"])
        self.jaws = Jaws(**self.physics["jaws"])
        for b in self.bins.values():
            bodies.make_bin(p, b[:2], self.bin_radius)
        self.arm = Arm(tuple(self.cfg["arm_base"]), self.cfg["tool_mm"])
        self.gripper = Gripper(p, self.jaws, self.pos, self.yaw)
        if self.closed:  # a restarted controller: the jaws still hold what they held
            self.gripper.close(self.pads)
        self.ids: dict[int, dict] = {}
        self.held: set[int] = set()
        self.pending: deque = deque()
        self.handled: set[str] = set()  # ids this grip touched on purpose (not disturbed)
        fresh = [o for o in self.objects if "quat" not in o]
        for o in self.objects:
            if not o["where"].startswith("bin:"):  # banked parts stay out of the simulation
                self.ids[self._spawn(o)] = o
        if self.closed:  # the pads take hold again of what lay between them
            self.step(0.05)
            self.held = self.gripper.between()
        if fresh:  # a new scene: let piles and touching parts find their rest, then start
            self.step(1.0)
            self.sync()
            for o in fresh:
                o["rest"] = rest_of(o)

    def _spawn(self, o: dict) -> int:
        """The part's body; a fresh one lowered onto the table, or onto what lies below it."""
        if "quat" in o:
            return bodies.make_part(self.p, o, self.cfg["table_friction"], self.cfg["rolling"])
        s = bodies.shape_of(o)
        o["shape"], o["body_yaw"] = s, float(o.get("body_yaw", 0.0))
        x, y = o["xyz"][:2]
        for lift in range(40):  # a part drawn over another lies on it
            o["xyz"] = [x, y, bodies.rest_height(s) + 0.05 + lift]
            bid = bodies.make_part(self.p, o, self.cfg["table_friction"], self.cfg["rolling"])
            self.p.performCollisionDetection()
            if not any(self.p.getClosestPoints(bid, other, 0.0) for other in self.ids):
                return bid
            self.p.removeBody(bid)
        return bid

    def step(self, seconds: float, path: Path | None = None) -> None:
        """Simulate `seconds`; `path(t)` (0..1) gives the carriage's target along the way."""
        n = max(1, math.ceil(seconds * self.cfg["hz"]))
        for k in range(1, n + 1):
            if path is not None:
                self.gripper.drive(*path(k / n))
            self.p.stepSimulation()
        self.steps += n
        self.sim_s += n / self.cfg["hz"]

    def ik_check(self, a: list[float], b: list[float], ya: float, yb: float) -> str | None:
        """The arm's inverse kinematics at points along a move and at its end (whose pose is
        kept: the state file's `arm_q`); the start was the last move's end."""
        m = int(self.cfg["ik_samples"])
        for k in range(1, m + 2):
            t = k / (m + 1)
            pt = [u + (v - u) * t for u, v in zip(a, b, strict=True)]
            bad = self.arm.reach(*pt, ya + (yb - ya) * t)
            if bad:
                return bad
        return None

    def move(self, x: float | None, y: float | None, z: float | None, feed: float | None,
             a: float | None = None) -> str | None:
        """Check the move (limits, reach) and queue it; `advance` carries it out.

        A controller acknowledges a motion line when it is queued (GRBL's 'ok'), so the
        reply does not wait for the physics; a grip or a dwell waits until it is done.
        """
        tgt, yaw, bad = self.target(x, y, z, a)
        if bad:
            return bad
        start, y0 = list(self.pos), self.yaw
        bad = self.ik_check(start, tgt, y0, yaw)
        if bad:
            return bad
        turn = abs(yaw - y0) / self.cfg["wrist_deg_s"]
        feed_s = self.timed(tgt, feed)
        self.pos, self.yaw = tgt, yaw
        self.pending.append(self._motion(start, tgt, y0, yaw, feed_s, turn))
        return None

    def _motion(self, start: list[float], tgt: list[float], y0: float, yaw: float,
                feed_s: float, turn_s: float) -> Iterator[None]:
        """One move, a slice of steps at a time (a generator: `advance` runs it).

        The carriage follows the trapezoid a motion controller plans (`accel`) at the commanded
        feed, so a part held by friction feels the acceleration, not a jump to full speed.
        """
        if not self.closed and min(start[2], tgt[2]) >= self.cfg["clear_z"]:
            self.gripper.place(tgt, yaw)  # jaws open, nothing below reach: a free jump
            return
        d = math.dist(start, tgt)
        total, share = profile(d, d / feed_s if feed_s > 0 else 0.0, self.cfg["accel"], turn_s)
        n = max(1, math.ceil(total * self.cfg["hz"]))
        for k0 in range(0, n, SLICE):
            m = min(SLICE, n - k0)

            def path(t: float, k0: int = k0, m: int = m):
                f = share((k0 + t * m) / n * total)
                return [u + (w - u) * f for u, w in zip(start, tgt, strict=True)], \
                    y0 + (yaw - y0) * f
            self.step(m / self.cfg["hz"], path)
            yield
        self.step(0.05, lambda t: (tgt, yaw))  # the servo settles
        self.held &= self.gripper.between()  # a part that slipped out is no longer held

    def advance(self, budget_s: float = 0.02) -> None:
        """Carry out queued motion for about `budget_s` of wall time."""
        end = time.perf_counter() + budget_s
        while self.pending and time.perf_counter() < end:
            if next(self.pending[0], StopIteration) is StopIteration:
                self.pending.popleft()

    def caught_up(self) -> bool:
        return not self.pending

    def where_now(self) -> list[float]:
        """The tool point as the carriage has it (the target once caught up)."""
        return list(self.pos) if not self.pending else [round(v, 3) for v in self.gripper.tool()]

    def abort(self) -> None:
        """Queued motion is dropped; the arm stays where the carriage stopped."""
        if self.pending:
            self.pending.clear()
            self.pos = list(self.gripper.tool())
            self.yaw = math.degrees(self.p.getJointState(self.gripper.id, YAW)[0])

    def finish(self) -> None:
        """Carry out every motion already acknowledged (before the state is written last)."""
        while self.pending:
            self.advance(1.0)

    def grip(self, close: bool) -> None:
        self.finish()  # the controller calls it once caught up; a direct call waits here
        if close and not self.closed:
            self.gripper.close()
            self.step(self.jaws.opening / 2 / self.jaws.close_speed + 0.15)
            self.held = self.gripper.between()
            got = [self.ids[b] for b in sorted(self.held) if b in self.ids]
            for o in got:
                o["where"] = "gripper"
                o["yaw"] = self.yaw
            near = self.nearest()
            self.handled |= {o["id"] for o in got} | ({near["id"]} if near else set())
            self.events.append({"grip": got[0]["id"] if got else None, "yaw": self.yaw,
                                "held": [o["id"] for o in got],
                                "near": near["id"] if near else None,
                                "sim_s": round(self.sim_s, 3)})
            self.disturbed()
        if not close and self.closed:
            was = [self.ids[b] for b in sorted(self.held) if b in self.ids]
            self.gripper.open()
            self.step(0.5)  # pads open and what they held falls and comes to rest
            self.held = set()
            self.disturbed()  # (it syncs every pose and place first)
            for o in was:
                self.events.append({"drop": o["id"], "where": o["where"],
                                    "sim_s": round(self.sim_s, 3)})
            for o in self.ids.values():  # what this grip handled lies still again
                if o["id"] in self.handled:
                    o["rest"] = rest_of(o)
            self.handled = set()
            self.bank()
        self.closed = close

    def nearest(self) -> dict | None:
        """The part whose centre lies within the jaws' opening of the tool point, if any."""
        x, y = self.pos[:2]
        best = min(self.ids.values(), default=None,
                   key=lambda o: math.dist(o["xyz"][:2], (x, y)))
        if best is None or math.dist(best["xyz"][:2], (x, y)) > self.jaws.opening:
            return None
        return best

    def bank(self) -> None:
        """Take the parts that came to rest in a bin out of the simulation (they stay there):
        a growing pile in a tray would cost steps and can touch nothing on the table."""
        for bid, o in list(self.ids.items()):
            if o["where"].startswith("bin:"):
                self.p.removeBody(bid)
                del self.ids[bid]

    def disturbed(self) -> None:
        """Count a part that moved since it last lay still, when this grip did not handle it
        (its target, gripped or missed, and what the jaws held are not disturbed but handled)."""
        self.sync()
        for o in self.ids.values():
            r = o.get("rest")
            if r is None or o["id"] in self.handled or o["where"] == "gripper":
                continue
            if math.dist(o["xyz"][:2], r[:2]) > self.cfg["moved_mm"]:
                o["disturbed"] = o.get("disturbed", 0) + 1
                o["rest"] = rest_of(o)

    def where(self, bid: int, xyz) -> str:
        if bid in self.held:
            return "gripper"
        for lab, b in self.bins.items():
            if max(abs(xyz[0] - b[0]), abs(xyz[1] - b[1])) <= self.bin_radius:
                return f"bin:{lab}"
        return "table"

    def sync(self) -> None:
        """Objects' poses and places from the bodies."""
        for bid, o in self.ids.items():
            pos, q = self.p.getBasePositionAndOrientation(bid)
            o["xyz"] = [round(float(v), 4) for v in pos]
            o["quat"] = [round(float(v), 7) for v in q]
            # the body's long axis (local x) in the arm frame, as the camera needs it
            m = self.p.getMatrixFromQuaternion(q)
            o["body_yaw"] = round(math.degrees(math.atan2(m[3], m[0])), 3)
            o["where"] = self.where(bid, pos)

    def do_home(self) -> None:
        self.finish()
        start, y0 = list(self.pos), self.yaw
        super().do_home()
        if self.closed and (self.held or self.gripper.between()):  # it carries what it holds
            self.held |= self.gripper.between()
            self.pending.append(self._motion(start, self.pos, y0, self.yaw,
                                             math.dist(start, self.pos) / self.max_feed * 60,
                                             abs(self.yaw - y0) / self.cfg["wrist_deg_s"]))
            self.finish()
        else:
            self.gripper.place(self.pos, self.yaw)

    def state(self) -> dict:
        started = hasattr(self, "p")
        if started:
            self.sync()
        s = super().state()
        s["world"] = "physics"
        s["physics"] = {"sim_s": round(self.sim_s, 3), "steps": self.steps,
                        "pads": self.gripper.travel() if started else None,
                        "arm_q": [round(v, 5) for v in self.arm.q] if started else None}
        return s


def rest_of(o: Mapping) -> list[float]:
    """Where a part lies still: its centre and body yaw (what `disturbed` compares with)."""
    return [*o["xyz"], o["body_yaw"]]


@contextlib.contextmanager
def quiet():
    """Send the process's own stdout and stderr (file descriptors 1, 2) to /dev/null a while."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        try:  # C's stdout buffer (pybullet's printf) goes to /dev/null too, not out later
            import ctypes

            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):
            pass
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)
