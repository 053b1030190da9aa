"""GRBL 1.1: G-code lines, one `ok`/`error:N` per line; `ALARM:N`, `[MSG:...]`, banner unprompted.

`G0/G1` answer `ok` when queued, not when done, so a pick ends with `G4 P0`, whose `ok` comes only
after the motion has ended. The gripper is whatever M-code the machine maps to it (spindle or
coolant pins, or a servo command), so both codes are settings. The wrist yaw of an oriented pick
is the `A` axis word (degrees, as the machine's `$103`/`$113` settings must make it), after Z.
"""

from __future__ import annotations

import math
import re

from pickplace.arm.protocols.base import Protocol, Reply, Step, decode, printable
from pickplace.arm.types import Move

_STATUS = re.compile(r"^<([A-Za-z]+)(?::\d+)?((?:\|[^|>]*)*)>$")
_BANNER = re.compile(r"^Grbl\s+(\S+)")


def _fmt(v: float) -> str:
    return f"{v:.3f}".rstrip("0").rstrip(".") if math.isfinite(v) else "nan"


class Grbl(Protocol):
    name = "grbl"
    eol = b"\n"

    def __init__(
        self,
        *,
        grip_close: str,
        grip_open: str,
        grip_dwell_s: float,
        home_command: str,
        setup_lines: tuple[str, ...] | list[str],
        rapid: bool,
        reply_s: float,
        home_s: float,
        startup_s: float,
        motion_margin: float,
    ):
        self.grip_close, self.grip_open, self.grip_dwell_s = grip_close, grip_open, grip_dwell_s
        self.home_command, self.setup_lines, self.rapid = home_command, list(setup_lines), rapid
        self.reply_s, self.home_s, self.startup_s = reply_s, home_s, startup_s
        self.motion_margin = motion_margin
        self.queued_s = 0.0  # motion queued since the last wait, for the G4 P0 timeout
        self.a_at: float | None = None  # the last A sent (None: unknown, e.g. after homing)

    def parse(self, line: bytes) -> Reply:
        try:
            return self._parse(line)
        except Exception:  # a parser must be total: anything odd is "unknown", never a crash
            return Reply("unknown", decode(line))

    def _parse(self, line: bytes) -> Reply:
        text = decode(line)
        if not printable(line.strip()):
            return Reply("unknown", text)
        if text == "ok":
            return Reply("ok", text)
        for kind in ("error", "ALARM"):
            if text.startswith(kind + ":"):
                num = text[len(kind) + 1 :]
                code = int(num) if num.isdigit() and len(num) < 6 else None
                return Reply("error" if kind == "error" else "alarm", text, code)
        if text.startswith("[MSG:") and text.endswith("]"):
            return Reply("msg", text[5:-1])
        if text.startswith("[") and text.endswith("]"):
            return Reply("info", text)
        m = _BANNER.match(text)
        if m:
            return Reply("banner", text, fields={"version": m.group(1)})
        m = _STATUS.match(text)
        if m:
            fields: dict = {"state": m.group(1)}
            for part in m.group(2).split("|")[1:]:
                key, _, val = part.partition(":")
                try:
                    fields[key] = [float(v) for v in val.split(",")] if val else []
                except ValueError:
                    fields[key] = val
            return Reply("status", text, fields=fields)
        if text == "":
            return Reply("info", "")
        return Reply("unknown", text)

    def hello(self) -> list[Step]:
        # A soft reset makes any grbl print its banner; a line sent before the banner is lost.
        return [Step("<ctrl-x>", ("banner",), "hello", self.startup_s, raw=b"\x18")]

    def setup(self) -> list[Step]:
        return [Step(s, ("ok",), "setup", self.reply_s) for s in self.setup_lines]

    def home(self) -> list[Step]:
        self.queued_s, self.a_at = 0.0, None
        return [Step(self.home_command, ("ok",), "home", self.home_s)]

    def status(self) -> Step:
        return Step("?", ("status",), "query", self.reply_s, raw=b"?")

    def steps(self, m: Move, pos: list[float | None]) -> list[Step]:
        if m.kind == "move":
            words = [("G0" if self.rapid else "G1")]
            dist = 0.0
            for i, (axis, v) in enumerate(zip("XYZ", (m.x, m.y, m.z), strict=True)):
                if v is not None:
                    words.append(f"{axis}{_fmt(v)}")
                    if pos[i] is not None:
                        dist += (v - pos[i]) ** 2
            if m.a is not None:
                words.append(f"A{_fmt(m.a)}")
                # GRBL's feed covers the A travel too (degrees as units): in the motion estimate
                if self.a_at is not None:
                    dist += (m.a - self.a_at) ** 2
                self.a_at = m.a
            if m.speed:
                words.append(f"F{_fmt(m.speed)}")
                self.queued_s += math.sqrt(dist) / m.speed * 60.0
            return [Step(" ".join(words), ("ok",), "move", self.reply_s, move=m)]
        if m.kind == "grip":
            # M3/M5 wait for queued motion (they sync the planner); the dwell lets the jaw close.
            code = self.grip_close if m.close else self.grip_open
            t, self.queued_s = self.queued_s, 0.0
            k = self.motion_margin
            return [
                Step(code, ("ok",), "grip", self.reply_s, t * k, move=m),
                Step(f"G4 P{_fmt(self.grip_dwell_s)}", ("ok",), "grip", self.reply_s,
                     self.grip_dwell_s * k, move=m),
            ]
        if m.kind == "wait":
            t, self.queued_s = self.queued_s, 0.0
            return [Step("G4 P0", ("ok",), "wait", self.reply_s, t * self.motion_margin, move=m)]
        raise ValueError(f"unknown move kind {m.kind!r}")

    def abort(self) -> list[bytes]:
        # feed hold stops motion with deceleration, then the soft reset flushes the queue
        return [b"!", b"\x18"]
