"""What every protocol provides to the runner, and the reply and step types they share."""

from __future__ import annotations

from dataclasses import dataclass, field

from pickplace.arm.types import Move

# Reply kinds the runner understands. "error"/"alarm" latch a fault; "unknown" (garbage) too when
# a reply is awaited, since the outcome of the command it answers is then unknown.
KINDS = ("ok", "error", "alarm", "msg", "banner", "status", "info", "prompt", "done", "unknown")


@dataclass(frozen=True)
class Reply:
    kind: str
    text: str = ""
    code: int | None = None
    seq: int | None = None  # uarm: the n of `$n ok`
    fields: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Step:
    """One command on the wire and what completes it.

    `expect` lists reply kinds that must arrive in order (ACL: completion then prompt). `query`
    steps change nothing on the arm, so they alone may be retried after a timeout. `motion_s` is
    the estimated motion time the reply may wait for (G4 P0, MOVED, HOME), added to the timeout.
    """

    line: str
    expect: tuple[str, ...] = ("ok",)
    role: str = "move"  # hello | setup | home | move | grip | wait | query | poll
    timeout_s: float = 2.0
    motion_s: float = 0.0
    raw: bytes | None = None  # real-time bytes sent as they are (grbl `?`, 0x18)
    move: Move | None = None

    @property
    def query(self) -> bool:
        return self.role in ("hello", "query", "poll")


def printable(b: bytes) -> bool:
    return all(32 <= c < 127 or c == 9 for c in b)


def decode(b: bytes) -> str:
    return b.decode("ascii", "replace").strip()


class Protocol:
    """Base: subclasses set the framing and implement steps and parsing."""

    name = "base"
    eol = b"\n"  # line end sent
    baud = 115200

    def frame(self, step: Step, seq: int) -> bytes:
        """Bytes on the wire for a step (`seq` numbers the command, for protocols that echo it)."""
        return step.raw if step.raw is not None else step.line.encode("ascii") + self.eol

    def parse(self, line: bytes) -> Reply:  # pragma: no cover - abstract
        raise NotImplementedError

    def partial(self, buf: bytes) -> int:
        """Bytes at the front of `buf` that form a whole reply without a line end (a prompt)."""
        return 0

    def hello(self) -> list[Step]:
        return []

    def setup(self) -> list[Step]:
        return []

    def home(self) -> list[Step]:
        return []

    def steps(self, m: Move, pos: list[float | None]) -> list[Step]:  # pragma: no cover
        raise NotImplementedError

    def abort(self) -> list[bytes]:
        return []

    def poll_done(self, reply: Reply) -> bool:
        return True
