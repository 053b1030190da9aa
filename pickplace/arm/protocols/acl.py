"""SCORBOT Controller-A/B ACL text over RS-232 (9600 8N1, CR line ends).

A move sets the coordinates of one point variable (SETPVC, tenths of a millimetre) and runs
`MOVED`, which returns only when the move has ended. The prompt and the completion text were not
confirmed by any source, so both are regexes in the settings; so is an error. The ER-4U's USB
controller does not speak this (see the README: it needs a bridge on its PC that accepts it).
An oriented pick sets the point's roll too (`SETPVC P1 R <tenths of a degree>`, the wrist roll
of an ACL Cartesian position X Y Z P R); a move without a yaw leaves R as the point last had it.
The R coordinate's name and unit are ACL's as documented for Controller-B, unconfirmed here.
"""

from __future__ import annotations

import math
import re

from pickplace.arm.protocols.base import Protocol, Reply, Step, decode, printable
from pickplace.arm.types import Move


class Acl(Protocol):
    name = "acl"
    eol = b"\r"
    baud = 9600

    def __init__(
        self,
        *,
        prompt_re: str,
        prompt_token: str,  # how the prompt begins; it ends no line
        done_re: str,
        error_re: str,
        point: str,
        max_speed: float,  # arm units (mm) per minute at SPEED 100
        grip_waits: bool,  # OPEN/CLOSE answer a completion before the prompt
        reply_s: float,
        home_min: float,  # homing can take minutes
        startup_s: float,
        motion_margin: float,
    ):
        self.prompt = re.compile(prompt_re)
        self.prompt_token = prompt_token.encode("ascii")
        self.done = re.compile(done_re)
        self.error = re.compile(error_re)
        self.point, self.max_speed, self.grip_waits = point, max_speed, grip_waits
        self.reply_s, self.home_s, self.startup_s = reply_s, home_min * 60.0, startup_s
        self.motion_margin = motion_margin
        self.speed_pct: int | None = None

    def parse(self, line: bytes) -> Reply:
        try:
            text = decode(line)
            if not printable(line.strip()):
                return Reply("unknown", text)
            for kind, rx in (("prompt", self.prompt), ("done", self.done), ("error", self.error)):
                if rx.search(text):
                    return Reply(kind, text)
            return Reply("info", text)  # echo and chatter: printable text is not a fault
        except Exception:
            return Reply("unknown", repr(line))

    def partial(self, buf: bytes) -> int:
        # the prompt is printed without a line end, and unprompted text may follow it at once
        tok = self.prompt_token
        if tok and buf.startswith(tok):
            return len(tok) + len(buf[len(tok):]) - len(buf[len(tok):].lstrip(b" "))
        return 0

    def hello(self) -> list[Step]:
        return [Step("", ("prompt",), "hello", self.startup_s)]

    def setup(self) -> list[Step]:
        self.speed_pct = None
        return [Step(f"DEFP {self.point}", ("prompt",), "setup", self.reply_s)]

    def home(self) -> list[Step]:
        return [Step("HOME", ("done", "prompt"), "home", self.home_s)]

    def steps(self, m: Move, pos: list[float | None]) -> list[Step]:
        if m.kind == "move":
            out = []
            if m.speed:
                pct = max(1, min(100, math.ceil(100.0 * m.speed / self.max_speed)))
                # rounding up could exceed the cap; never ask for more than was planned
                if pct * self.max_speed / 100.0 > m.speed and pct > 1:
                    pct -= 1
                if pct != self.speed_pct:
                    out.append(Step(f"SPEED {pct}", ("prompt",), "setup", self.reply_s))
                    self.speed_pct = pct
            dist = 0.0
            for i, (axis, v) in enumerate(zip("XYZ", (m.x, m.y, m.z), strict=True)):
                v = v if v is not None else pos[i]
                if v is None:
                    continue
                if pos[i] is not None:
                    dist += (v - pos[i]) ** 2
                tenths = round(v * 10) if math.isfinite(v) else 0
                out.append(Step(f"SETPVC {self.point} {axis} {tenths}", ("prompt",), "setup",
                                self.reply_s, move=m))
            if m.a is not None:
                tenths = round(m.a * 10) if math.isfinite(m.a) else 0
                out.append(Step(f"SETPVC {self.point} R {tenths}", ("prompt",), "setup",
                                self.reply_s, move=m))
            speed = (self.speed_pct or 100) * self.max_speed / 100.0
            t = math.sqrt(dist) / speed * 60.0
            out.append(Step(f"MOVED {self.point}", ("done", "prompt"), "move", self.reply_s,
                            t * self.motion_margin + 1.0, move=m))
            return out
        if m.kind == "grip":
            expect = ("done", "prompt") if self.grip_waits else ("prompt",)
            return [Step("CLOSE" if m.close else "OPEN", expect, "grip", self.reply_s, 2.0,
                         move=m)]
        if m.kind == "wait":
            return []  # MOVED already waited for the end of every move
        raise ValueError(f"unknown move kind {m.kind!r}")

    def abort(self) -> list[bytes]:
        return [b"A\r"]
