"""uArm Swift Pro: `#n <cmd>\\n` -> `$n ok [values]` or `$n E20..E25`; `@...` reports unprompted.

Replies are matched by n, so a late answer to an earlier query can never acknowledge a move. The
arm has absolute encoders and no homing cycle: "homing" is a move to the configured home pose.
The moving-check command and the abort were not confirmed by a source: both are settings.
The wrist yaw is not sent: the configs give the uArm no wrist (`limits.a: null`), so the planner
never orients its picks and the limits refuse any move that names a yaw before a byte goes out.
"""

from __future__ import annotations

import math
import re

from pickplace.arm.protocols.base import Protocol, Reply, Step, decode, printable
from pickplace.arm.types import Move

_REPLY = re.compile(r"^\$(\d{1,4})\s+(ok|E\d+)\b\s*(.*)$")
ERRORS = {20: "unknown command", 21: "bad parameter", 22: "out of range", 23: "buffer full",
          24: "power lost", 25: "operation failed"}


def _fmt(v: float) -> str:
    return f"{v:.2f}".rstrip("0").rstrip(".") if math.isfinite(v) else "nan"


class Uarm(Protocol):
    name = "uarm"
    eol = b"\n"

    def __init__(
        self,
        *,
        home_pose: tuple[float, float, float] | list[float],
        grip_close: str,
        grip_open: str,
        moving_query: str,
        moving_re: str,
        abort_line: str,
        grip_dwell_s: float,
        reply_s: float,
        home_s: float,
        startup_s: float,
        motion_margin: float,
    ):
        self.home_pose = tuple(float(v) for v in home_pose)
        self.grip_close, self.grip_open = grip_close, grip_open
        self.moving_query, self.moving = moving_query, re.compile(moving_re)
        self.abort_line, self.grip_dwell_s = abort_line, grip_dwell_s
        self.reply_s, self.home_s, self.startup_s = reply_s, home_s, startup_s
        self.motion_margin = motion_margin
        self.queued_s = 0.0

    def frame(self, step: Step, seq: int) -> bytes:
        if step.raw is not None:
            return step.raw
        return f"#{seq} {step.line}".encode("ascii") + self.eol

    def parse(self, line: bytes) -> Reply:
        try:
            text = decode(line)
            if not printable(line.strip()):
                return Reply("unknown", text)
            m = _REPLY.match(text)
            if m:
                seq, word, rest = int(m.group(1)), m.group(2), m.group(3)
                if word == "ok":
                    return Reply("ok", text, seq=seq, fields={"values": rest})
                code = int(word[1:]) if word[1:].isdigit() and len(word) < 8 else None
                return Reply("error", f"{text} ({ERRORS.get(code, 'error')})", code, seq)
            if text.startswith("@"):
                return Reply("msg", text)
            if text == "":
                return Reply("info", "")
            return Reply("unknown", text)
        except Exception:
            return Reply("unknown", repr(line))

    def hello(self) -> list[Step]:
        return [Step("P2220", ("ok",), "hello", self.startup_s)]

    def home(self) -> list[Step]:
        x, y, z = self.home_pose
        self.queued_s = 0.0
        return [
            Step(f"G0 X{_fmt(x)} Y{_fmt(y)} Z{_fmt(z)} F3000", ("ok",), "home", self.home_s),
            Step(self.moving_query, ("ok",), "poll", self.reply_s, self.home_s),
        ]

    def poll_done(self, reply: Reply) -> bool:
        return not self.moving.search(reply.fields.get("values", ""))

    def steps(self, m: Move, pos: list[float | None]) -> list[Step]:
        if m.kind == "move":
            words, dist = ["G0"], 0.0
            for i, (axis, v) in enumerate(zip("XYZ", (m.x, m.y, m.z), strict=True)):
                v = v if v is not None else pos[i]  # the uArm wants all three axes
                if v is None:
                    continue
                words.append(f"{axis}{_fmt(v)}")
                if pos[i] is not None:
                    dist += (v - pos[i]) ** 2
            if m.speed:
                words.append(f"F{_fmt(m.speed)}")
                self.queued_s += math.sqrt(dist) / m.speed * 60.0
            return [Step(" ".join(words), ("ok",), "move", self.reply_s, move=m)]
        if m.kind == "grip":
            t, self.queued_s = self.queued_s, 0.0
            k = self.motion_margin
            return [
                Step(self.moving_query, ("ok",), "poll", self.reply_s, t * k + 1.0, move=m),
                Step(self.grip_close if m.close else self.grip_open, ("ok",), "grip",
                     self.reply_s, self.grip_dwell_s * k, move=m),
            ]
        if m.kind == "wait":
            t, self.queued_s = self.queued_s, 0.0
            return [Step(self.moving_query, ("ok",), "poll", self.reply_s,
                         t * self.motion_margin + 1.0, move=m)]
        raise ValueError(f"unknown move kind {m.kind!r}")

    def abort(self) -> list[bytes]:
        return [f"#9999 {self.abort_line}".encode("ascii") + self.eol]
