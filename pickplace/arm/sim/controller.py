"""A simulated arm controller, run as its own process behind a pty pair or a TCP socket.

`python -m pickplace.arm.sim --protocol grbl|acl --pty --state FILE [--scene FILE] [faults]`
prints `PTY /dev/pts/N` (or `SOCKET socket://127.0.0.1:PORT`) and then speaks the controller's
real framing there, so the runner exercises exactly the serial code a real port gets. Every
command is recorded, and the state file (rewritten after each command and on exit) says where
the arm is and where each object ended up. Faults for tests: --fail-after N (error reply to
command N+1), --alarm-after N, --garbage-after N, --silent-after N, --disconnect-after N.

`--parent PID` (what deploy passes) ties the controller's life to that process: it asks Linux
for a SIGTERM when its parent dies (prctl PR_SET_PDEATHSIG) and also stops when it finds itself
reparented, so that a deploy killed with SIGKILL leaves no controller holding the pty. On a pty
the controller also drops its own hold of the slave once the peer has spoken: the peer hanging
up then reads as EIO on the master, and the controller ends as on a disconnect. Either way it
carries out the motion it acknowledged and writes its state on the way out.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import re
import select
import signal
import socket
import sys
import time
import tty
from collections import deque

from pickplace.arm.sim.settings import physics_settings, sim_arm, world_settings
from pickplace.arm.sim.world import World, load_scene, save_state

GARBAGE = b"\xff\xfe\x00o\x80k?\x1b[\r\n"


class Controller:
    """Common part: line assembly, blocking commands, fault injection, the command record."""

    eol = b"\r\n"

    def __init__(self, world: World, faults: dict, echo: bool = False):
        self.w, self.f, self.echo = world, faults, echo
        self.buf, self.lines = b"", deque()
        self.out = bytearray()
        self.blocked: tuple[float, object] | None = None
        self.n = sum(1 for c in world.commands if "n" in c)
        self.disconnect = False
        self.dirty = True

    def emit(self, text: str | bytes) -> None:
        self.out += (text.encode() if isinstance(text, str) else text) + self.eol

    def realtime(self, c: int) -> bool:
        return False

    def feed(self, data: bytes) -> None:
        for c in data:
            if self.realtime(c):
                continue
            if c in (10, 13):
                self.lines.append(self.buf)
                self.buf = b""
            else:
                self.buf += bytes([c])

    def record(self, line: str, result: str, executed: bool) -> None:
        self.w.commands.append({"n": self.n, "t": time.time(), "line": line, "result": result,
                                "executed": executed})
        self.dirty = True

    def pump(self) -> None:
        now = time.monotonic()
        if self.blocked and now >= self.blocked[0] and self.w.caught_up():
            fn, self.blocked = self.blocked[1], None
            fn()
        while self.blocked is None and self.lines and not self.disconnect:
            raw = self.lines.popleft()
            text = raw.decode("ascii", "replace").strip()
            if not text and not self.empty_ok():
                continue
            self.one(text)

    def empty_ok(self) -> bool:
        return False

    def one(self, text: str) -> None:
        k = self.n + 1
        f = self.f
        if f.get("disconnect_after") is not None and k > f["disconnect_after"]:
            self.disconnect = True
            return
        self.n = k
        if f.get("silent_after") is not None and k > f["silent_after"]:
            self.record(text, "ignored (silent)", False)
            return
        if self.echo:
            self.emit(text)
        if f.get("fail_after") is not None and k == f["fail_after"] + 1:
            self.record(text, "error (injected)", False)
            self.emit(self.injected_error())
            self.after(k)
            return
        garbage = f.get("garbage_after") is not None and k == f["garbage_after"] + 1

        def reply(lines: list[str], result: str) -> None:
            self.record(text, result + (" (garbage reply)" if garbage else ""), True)
            if garbage:
                self.out += GARBAGE
            else:
                for ln in lines:
                    self.emit(ln) if ln != ">" else self.prompt()
            self.after(k)

        self.execute(text, reply)

    def prompt(self) -> None:
        self.out += b">"

    def after(self, k: int) -> None:
        if self.f.get("alarm_after") is not None and k == self.f["alarm_after"]:
            self.raise_alarm()

    def block(self, due: float, fn) -> None:
        self.blocked = (due, fn)

    def injected_error(self) -> str:  # pragma: no cover - per protocol
        raise NotImplementedError

    def raise_alarm(self) -> None:  # pragma: no cover - per protocol
        raise NotImplementedError

    def execute(self, text: str, reply) -> None:  # pragma: no cover - per protocol
        raise NotImplementedError


_WORD = re.compile(r"([A-Z])\s*([-+]?\d*\.?\d+)")


class GrblSim(Controller):
    BANNER = "Grbl 1.1h ['$' for help]"

    def __init__(self, world, faults, echo=False):
        super().__init__(world, faults, echo)
        self.reset_banner()

    def reset_banner(self) -> None:
        self.emit(self.BANNER)
        if not self.w.homed:
            self.w.alarm = self.w.alarm or "homing required"
            self.emit("[MSG:'$H'|'$X' to unlock]")

    def realtime(self, c: int) -> bool:
        if c == ord("?"):
            moving = time.monotonic() < self.w.busy_until or not self.w.caught_up()
            st = "Alarm" if self.w.alarm else ("Run" if moving else "Idle")
            p = ",".join(f"{v:.3f}" for v in self.w.where_now())
            self.out += f"<{st}|MPos:{p}|FS:0,0>\r\n".encode()
        elif c in (ord("!"), ord("~"), 0x18):
            self.w.commands.append({"rt": chr(c) if c != 0x18 else "ctrl-x", "t": time.time()})
            self.dirty = True
            if c == 0x18:
                if time.monotonic() < self.w.busy_until or not self.w.caught_up():
                    # a reset during motion loses position
                    self.w.homed, self.w.alarm = False, "reset while in motion"
                    self.emit("ALARM:3")
                self.w.busy_until = time.monotonic()
                self.w.abort()
                self.lines.clear()
                self.buf, self.blocked = b"", None
                self.reset_banner()
        else:
            return False
        return True

    def injected_error(self) -> str:
        return "error:20"

    def raise_alarm(self) -> None:
        self.w.alarm, self.w.homed = "hard limit", False
        self.emit("ALARM:1")

    def execute(self, text: str, reply) -> None:
        w = self.w
        up = text.upper().replace(" ", "")
        if up == "$H":
            def done():
                w.do_home()
                reply(["ok"], "ok")
            self.block(w.idle_at() + w.homing_s * w.time_scale, done)
            return
        if up == "$X":
            w.alarm = None
            return reply(["[MSG:Caution: Unlocked]", "ok"], "ok")
        if w.alarm:
            return reply(["error:9"], "error:9 (alarm lock)")
        words = dict(_WORD.findall(text.upper()))
        g, m = words.get("G"), words.get("M")
        if g in ("0", "1", "00", "01"):
            xyz = [float(words[a]) if a in words else None for a in "XYZ"]
            a = float(words["A"]) if "A" in words else None  # the wrist yaw, degrees
            bad = w.move(*xyz, float(words["F"]) if "F" in words else None, a)
            if bad:
                w.alarm, w.homed = f"soft limit: {bad}", False
                reply(["ALARM:2"], f"alarm: soft limit {bad}")
                return
            return reply(["ok"], "ok")
        if g == "4":
            p = float(words.get("P", 0))
            self.block(w.idle_at() + p * w.time_scale, lambda: reply(["ok"], "ok"))
            return
        if g in ("21", "90") or text == "":
            return reply(["ok"], "ok")
        if m in ("3", "5"):
            def grip():
                w.grip(m == "3")
                reply(["ok"], "ok")
            self.block(w.idle_at(), grip)
            return
        reply(["error:20"], "error:20 (unsupported)")


class AclSim(Controller):
    eol = b"\r\n"

    def __init__(self, world, faults, echo=True):
        super().__init__(world, faults, echo)
        self.points: dict[str, list] = {}
        self.speed = 50
        self.emit("SCORBOT simulated Controller-A")
        self.prompt()

    def empty_ok(self) -> bool:
        return True

    def feed(self, data: bytes) -> None:
        super().feed(data)
        # `A` aborts at once, as Controller-A does, even while a MOVED waits for its motion:
        # the waiting command never completes (no "Done.") and the lines queued behind go
        if self.blocked is not None and any(ln.strip().upper() == b"A" for ln in self.lines):
            self.lines.clear()
            self.blocked = None
            self.w.busy_until = time.monotonic()
            self.w.abort()
            self.record("A", "abort (during motion)", True)
            self.prompt()

    def injected_error(self) -> str:
        return "*** COMMAND FAILED"

    def raise_alarm(self) -> None:
        self.w.alarm, self.w.homed = "impact", False
        self.emit("*** IMPACT PROTECTION ACTIVATED")

    def emit_prompt(self, reply, lines, result):
        reply(lines + [">"], result)

    def execute(self, text: str, reply) -> None:
        w = self.w
        parts = text.upper().split()
        cmd = parts[0] if parts else ""
        if cmd == "":
            return reply([">"], "prompt")
        if cmd == "A":
            w.busy_until = time.monotonic()
            w.abort()
            return reply([">"], "abort")
        if cmd in ("CLRBUF",):
            return reply([">"], "ok")
        if cmd == "HOME":
            def done():
                w.do_home()
                reply(["Done.", ">"], "done")
            self.block(w.idle_at() + w.homing_s * w.time_scale, done)
            return
        if w.alarm and cmd in ("MOVED", "MOVE", "OPEN", "CLOSE"):
            return reply(["*** CONTROL DISABLED", ">"], "error (alarm)")
        if cmd == "DEFP" and len(parts) == 2:
            self.points[parts[1]] = [None, None, None, None]  # X Y Z and the roll R
            return reply([">"], "ok")
        if cmd == "SPEED" and len(parts) == 2 and parts[1].isdigit():
            self.speed = max(1, min(100, int(parts[1])))
            return reply([">"], "ok")
        if (cmd == "SETPVC" and len(parts) == 4 and parts[1] in self.points
                and parts[2] in ("X", "Y", "Z", "R")):
            try:
                self.points[parts[1]]["XYZR".index(parts[2])] = int(parts[3]) / 10.0
            except ValueError:
                return reply(["*** BAD VALUE", ">"], "error (bad value)")
            return reply([">"], "ok")
        if cmd in ("MOVED", "MOVE") and len(parts) == 2 and parts[1] in self.points:
            if not w.homed:
                return reply(["*** HOMING NOT DONE", ">"], "error (not homed)")
            x, y, z, r = self.points[parts[1]]
            bad = w.move(x, y, z, w.max_feed * self.speed / 100.0, r)
            if bad:
                return reply([f"*** POSITION OUT OF RANGE ({bad})", ">"], f"error ({bad})")
            if cmd == "MOVE":
                return reply([">"], "ok")
            self.block(w.idle_at(), lambda: reply(["Done.", ">"], "done"))
            return
        if cmd in ("OPEN", "CLOSE"):
            def grip():
                w.grip(cmd == "CLOSE")
                reply(["Done.", ">"], "done")
            self.block(w.idle_at() + 0.2 * w.time_scale, grip)
            return
        reply(["*** UNKNOWN COMMAND", ">"], "error (unknown)")


def _floats(s: str | None, n: int):
    if s is None:
        return None
    v = tuple(float(t) for t in s.split(","))
    if len(v) != n:
        raise SystemExit(f"sim: expected {n} comma-separated numbers, got {s!r}")
    return v


def parse_args(argv=None):
    ap = argparse.ArgumentParser(prog="python -m pickplace.arm.sim", description=__doc__)
    ap.add_argument("--protocol", choices=("grbl", "acl"), default="grbl")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--pty", action="store_true", help="serve on a pty pair (default)")
    where.add_argument("--socket", type=int, metavar="PORT", help="127.0.0.1:PORT (0: any free)")
    ap.add_argument("--state", required=True, help="JSON state file, rewritten after each command")
    ap.add_argument("--scene", help="objects and bins (or a previous --state file to continue)")
    # Every setting comes from the arm config deploy composes for arm=sim: --arm (deploy passes
    # its own), else composed here (configs/arm/sim.yaml); the flags below override it.
    ap.add_argument("--arm", help="the composed arm config as JSON (default: arm=sim's)")
    ap.add_argument("--limits", help="x0,x1,y0,y1,z0,z1 (default: arm.limits)")
    ap.add_argument("--reach", help="rmin,rmax horizontal reach from the base")
    ap.add_argument("--wrist", help="amin,amax wrist yaw range, degrees")
    ap.add_argument("--home", help="x,y,z after homing (default: arm.home)")
    ap.add_argument("--time-scale", type=float, help="seconds simulated per second")
    ap.add_argument("--homing-s", type=float)
    ap.add_argument("--max-feed", type=float, help="per minute (ACL: SPEED 100)")
    ap.add_argument("--echo", action="store_true", help="echo each command (acl)")
    ap.add_argument("--world", choices=("point", "physics"),
                    help="point: a grip within grip_radius takes the part; physics: pybullet")
    ap.add_argument("--physics", help="physics settings as JSON, over arm.sim.physics")
    for k in ("fail", "alarm", "garbage", "silent", "disconnect"):
        ap.add_argument(f"--{k}-after", type=int, metavar="N")
    ap.add_argument("--parent", type=int, metavar="PID",
                    help="end when this process (the one that started it) ends")
    return ap.parse_args(argv)


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def watch_parent(parent: int | None, stop: list) -> None:
    """Have the kernel send SIGTERM when the parent dies (Linux), and stop now if it already
    has (it died before the request: this process was reparented)."""
    if parent is None:
        return
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the getppid checks still end it
            pass
    orphaned(parent, stop)


def orphaned(parent: int | None, stop: list) -> bool:
    """True (and a stop asked) when the parent given by --parent is gone."""
    if parent is not None and os.getppid() != parent:
        stop.append(1)
        return True
    return False


def main(argv=None) -> None:
    a = parse_args(argv)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    watch_parent(a.parent, stop)  # first: building the physics world takes a while
    arm = json.loads(a.arm) if a.arm else sim_arm()
    kw = world_settings(arm, a.protocol)
    given = dict(limits=_floats(a.limits, 6), reach=_floats(a.reach, 2), home=_floats(a.home, 3),
                 a_limits=_floats(a.wrist, 2), time_scale=a.time_scale, homing_s=a.homing_s,
                 max_feed=a.max_feed)
    kw.update({k: v for k, v in given.items() if v is not None})
    if (a.world or arm["world"]) == "physics":  # the point world never loads pybullet
        from pickplace.arm.sim.physics import PhysicsWorld

        try:
            physics = physics_settings(json.loads(a.physics or "{}"), arm["sim"]["physics"])
        except (ValueError, json.JSONDecodeError) as e:
            raise SystemExit(f"sim: --physics: {e}") from None
        w = PhysicsWorld(**kw, physics=physics)
    else:
        w = World(**kw)
    w.pos = list(w.home)
    if a.scene:
        load_scene(a.scene, w)
    w.start()
    faults = {f"{k}_after": getattr(a, f"{k}_after")
              for k in ("fail", "alarm", "garbage", "silent", "disconnect")}
    make = GrblSim if a.protocol == "grbl" else AclSim
    slave = [None]  # the controller's own hold of the pty's slave side, until the peer speaks
    if a.socket is not None:
        srv = socket.create_server(("127.0.0.1", a.socket))
        print(f"SOCKET socket://127.0.0.1:{srv.getsockname()[1]}", flush=True)
    else:
        master, slave[0] = os.openpty()
        tty.setraw(slave[0])  # no echo, no CR/LF translation: bytes pass as a serial line would
        print(f"PTY {os.ttyname(slave[0])}", flush=True)
    save_state(a.state, w)

    def spoke() -> None:  # the peer has the slave open: from now on its hang-up is an EIO
        if slave[0] is not None:
            os.close(slave[0])
            slave[0] = None

    while not stop and not orphaned(a.parent, stop):
        if a.socket is not None:
            r, _, _ = select.select([srv], [], [], 0.2)
            if not r:
                continue
            conn, _ = srv.accept()
            fd = conn.fileno()
        else:
            fd = master
        ctrl = make(w, faults, a.echo) if a.protocol == "acl" else make(w, faults)
        gone = serve(fd, ctrl, a.state, stop, a.parent, spoke if a.socket is None else None)
        if a.socket is not None:
            conn.close()
        if ctrl.disconnect or a.socket is None and gone:
            break
    w.finish()  # motion already acknowledged is carried out before the last state is written
    save_state(a.state, w)
    if a.socket is None:
        os.close(master)  # the other side now reads EOF/EIO: a disconnect
        if slave[0] is not None:
            if stop == []:
                time.sleep(0.05)
            os.close(slave[0])
    sys.exit(0)


def serve(fd: int, ctrl: Controller, state: str, stop: list, parent: int | None = None,
          spoke=None) -> bool:
    """Talk on fd until stopped, told to disconnect, the peer goes or (with `parent`) the
    parent does; True when the peer went. `spoke()` is called when the peer first sends."""
    while not stop and not ctrl.disconnect and not orphaned(parent, stop):
        if ctrl.out:  # a banner or prompt goes out before waiting for input
            try:
                os.write(fd, bytes(ctrl.out))
            except OSError:
                return True
            ctrl.out.clear()
        ctrl.w.advance()  # the physics world's queued motion, a slice between reads
        now = time.monotonic()
        wait = 0.2 if ctrl.blocked is None else max(0.0, min(0.2, ctrl.blocked[0] - now))
        if not ctrl.w.caught_up():
            wait = 0.0
        try:
            r, _, _ = select.select([fd], [], [], wait)
        except InterruptedError:
            continue
        if r:
            try:
                data = os.read(fd, 4096)
            except OSError:
                return True
            if not data:
                return True
            if spoke is not None:
                spoke()
                spoke = None
            ctrl.feed(data)
        ctrl.pump()
        if ctrl.out:
            try:
                os.write(fd, bytes(ctrl.out))
            except OSError:
                return True
            ctrl.out.clear()
        if ctrl.dirty:
            save_state(state, ctrl.w)
            ctrl.dirty = False
    if stop:
        _drain(fd, ctrl, state)
    return False


def _drain(fd: int, ctrl: Controller, state: str) -> None:
    """On a stop, take in what the peer already sent (an abort just before it hung up), so the
    recorded state holds every byte that reached the controller, however loaded the machine."""
    while True:
        try:
            r, _, _ = select.select([fd], [], [], 0.05)
            data = os.read(fd, 4096) if r else b""
        except OSError:
            data = b""
        if not data:
            break
        ctrl.feed(data)
        ctrl.w.finish()  # what was acknowledged moves first, so a line behind it can run
        ctrl.pump()
    save_state(state, ctrl.w)


if __name__ == "__main__":
    main()
