"""Helpers for the arm tests: a simulated controller process and a fake peer over a real pty."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import tty
from pathlib import Path

import pytest

from pickplace.arm.journal import Journal
from pickplace.arm.planner import Heights, Transform, plan
from pickplace.arm.protocols import make_protocol
from pickplace.arm.runner import Runner
from pickplace.arm.sim.settings import sim_arm
from pickplace.arm.transport import Link, open_port

BINS = {"CAP": (-250.0, 80.0, 40.0), "RES": (250.0, 80.0, 40.0)}
HEIGHTS = Heights(80.0, 30.0, 2.0, 60.0)
TRANSFORM = Transform((-150.0, 120.0), 0.0, 10.0)
HOME = (0.0, 150.0, 150.0)
FAST = {"grbl": {"reply_s": 0.4, "startup_s": 1.0, "home_s": 2.0},
        "acl": {"reply_s": 0.4, "startup_s": 1.0, "home_min": 0.05}}


def detections(n: int = 6) -> list[dict]:
    return [{"label": "CAP" if k % 2 else "RES", "score": 0.9,
             "center_cm": [2.0 + 4.3 * k, 3.0 + 2.1 * k]} for k in range(n)]


def picks_for(dets, speed: float = 3000.0):
    return plan(dets, TRANSFORM, BINS, HEIGHTS, speed, speed)[0]


class Sim:
    """The simulated controller as its own process, with a scene built from detections."""

    def __init__(self, tmp: Path, protocol: str, dets=None, scene: Path | None = None, *flags):
        self.state = tmp / f"state_{len(list(tmp.glob('state_*')))}.json"
        if scene is None:
            scene = tmp / "scene.json"
            objs = [{"id": f"o{k}", "label": d["label"],
                     "xyz": [*TRANSFORM.apply(d["center_cm"]), HEIGHTS.pick_z]}
                    for k, d in enumerate(dets or [])]
            scene.write_text(json.dumps({"objects": objs, "bins": {k: list(v) for k, v in
                                                                     BINS.items()}}))
        args = [sys.executable, "-m", "pickplace.arm.sim", "--protocol", protocol, "--pty",
                "--arm", json.dumps(sim_arm()),  # deploy's own config, composed once here
                "--state", str(self.state), "--scene", str(scene), "--reach=60,420",
                "--limits=-300,300,60,400,-5,200", *flags]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True)
        self.path = self.proc.stdout.readline().split()[1]

    def stop(self) -> dict:
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait(10)
        return json.loads(self.state.read_text())


def runner_for(sim: Sim, protocol: str, journal: Path, log: Path | None = None):
    link = Link(open_port(sim.path, 115200, "none"), log)
    r = Runner(link, make_protocol(protocol, FAST[protocol]), Journal(journal), HOME,
               say=lambda s: None)
    return r, link


class Peer:
    """A fake controller on the master side of a pty: `reply(line) -> bytes` answers each line."""

    def __init__(self, reply, eol=b"\n", greeting: bytes = b""):
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.slave = slave
        self.path = os.ttyname(slave)
        self.lines: list[bytes] = []
        self.reply, self.eol = reply, eol
        self.stop = False
        if greeting:
            os.write(self.master, greeting)
        self.t = threading.Thread(target=self._loop, daemon=True)
        self.t.start()

    def _loop(self):
        import select

        buf = b""
        while not self.stop:
            r, _, _ = select.select([self.master], [], [], 0.05)
            if not r:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            for c in data:
                if c == 0x18 or c == ord("?") or c == ord("!"):
                    self.lines.append(bytes([c]))
                    out = self.reply(bytes([c]))
                elif c in self.eol:
                    self.lines.append(buf)
                    out, buf = self.reply(buf), b""
                else:
                    buf += bytes([c])
                    continue
                if out:
                    os.write(self.master, out)

    def close(self):
        self.stop = True
        self.t.join(2)
        os.close(self.master)
        os.close(self.slave)


@pytest.fixture
def peer():
    made = []

    def make(*a, **k):
        p = Peer(*a, **k)
        made.append(p)
        return p

    yield make
    for p in made:
        p.close()
