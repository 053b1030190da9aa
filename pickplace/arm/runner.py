"""Runs planned picks on an arm: homing first, a timeout per command, faults latched, a journal.

Safety rules (docs/arm-protocols.md): a command whose outcome is unknown (timeout, disconnect)
is never retried, only queries are; an error, alarm, timeout, garbage reply or disconnect sends
the protocol's abort, latches the fault (homing is forgotten) and stops with a one-line reason.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence

from pickplace.arm.journal import Journal
from pickplace.arm.protocols.base import Protocol, Reply, Step
from pickplace.arm.transport import Disconnected, Link
from pickplace.arm.types import Move, Pick


class ArmFault(RuntimeError):
    """The arm was stopped; str() is the one-line reason."""


class Runner:
    def __init__(
        self,
        link: Link,
        protocol: Protocol,
        journal: Journal | None = None,
        home_pos: Sequence[float] | None = None,
        query_retries: int = 2,
        poll_interval_s: float = 0.02,
        say: Callable[[str], None] = print,
    ):
        self.link, self.p, self.journal = link, protocol, journal
        self.home_pos = list(home_pos) if home_pos is not None else [None, None, None]
        self.query_retries, self.poll_interval_s, self.say = query_retries, poll_interval_s, say
        self.fault: str | None = None
        self.homed = False
        self.pos: list[float | None] = [None, None, None]
        self.seq = 0
        self.first_move_t: float | None = None  # perf_counter when a job's first command left
        self.job = ""
        self.pick = ""
        self.step = ""  # the name of the pick's step in flight (journalled with its commands)
        # What a watcher (the cell console) reads from another thread: the line in flight, the
        # jaws as last commanded, the picks of the job done so far
        self.in_flight: str | None = None
        self.gripper: str | None = None  # "open" | "closed"; None before the first grip
        self.done_ids: list[str] = []
        # Called before each move of a pick (the console's pause holds here: the move in flight
        # finishes first); it raises to stop the job
        self.gate: Callable[[], None] | None = None
        self.operator: str | None = None  # an Abort's reason (`interrupt`)
        self.stopping = threading.Lock()

    def _j(self, sync: bool = True, **rec) -> None:
        # Synced where it matters: before a command leaves and when a pick is done; the
        # records between ride on the next sync (a lost "ok" only makes resume more careful).
        if self.journal:
            self.journal.write(sync, job=self.job, **rec)

    def interrupt(self, reason: str) -> None:
        """Abort from another thread (the console's Abort): the protocol's stop goes out now,
        the fault is latched with `reason`, and a wait for a reply ends at once, so the job's
        thread stops with this fault; the move in flight is of unknown outcome, never retried."""
        self.operator = reason  # whichever thread latches the fault, this is its reason
        self.link.interrupt()  # then no command leaves, only the stop below
        self.stop(reason)

    def stop(self, reason: str) -> ArmFault:
        """Send the abort, latch the fault, forget homing; returns the exception to raise."""
        with self.stopping:  # the job's thread and an Abort's may both get here
            if self.fault is not None:
                return ArmFault(self.fault)
            self.fault = reason = self.operator or reason
            self.homed = False
            for b in self.p.abort():
                try:
                    self.link.write(b, stop=True)
                except Disconnected:
                    break
            self._j(event="fault", pick=self.pick or None, reason=reason)
        return ArmFault(self.fault)

    def transact(self, step: Step) -> Reply:
        """Send one step and wait for what completes it; a fault raises ArmFault."""
        if self.fault:
            raise ArmFault(f"fault latched: {self.fault}")
        tries = 1 + (self.query_retries if step.query else 0)
        for attempt in range(tries):
            while True:
                self.seq = self.seq % 9999 + 1
                reply, missing = self._once(step)
                if reply is not None and step.role == "poll" and not self.p.poll_done(reply):
                    time.sleep(self.poll_interval_s)  # a moving answer: ask again, it's a query
                    continue
                break
            if reply is not None:
                return reply
            if attempt + 1 < tries:
                self.say(f"arm: no {missing!r} to {step.line!r}; query retried")
        what = "query" if step.query else "outcome unknown, not retried"
        raise self.stop(
            f"timeout: no {missing!r} for {step.line!r} within "
            f"{step.timeout_s + step.motion_s:.1f} s ({what})"
        )

    def _once(self, step: Step) -> tuple[Reply | None, str]:
        wire = self.p.frame(step, self.seq)
        text = wire.decode("ascii", "replace").strip() if step.raw is None else step.line
        try:
            if step.role != "hello":
                for line in self.link.pending(self.p.partial):
                    if line.strip():
                        self._unprompted(self.p.parse(line), text)
            self._j(event="cmd", pick=self.pick or None, n=self.seq, line=text, state="sent",
                    **({"step": self.step} if self.pick else {}))  # did the jaws close?
            if self.pick and self.first_move_t is None:
                self.first_move_t = time.perf_counter()
            self.in_flight = text
            self.link.write(wire)
            deadline = time.monotonic() + step.timeout_s + step.motion_s
            need = list(step.expect)
            last = None
            while need:
                line = self.link.read_line(deadline, self.p.partial)
                if line is None:
                    return None, need[0]
                if not line.strip():
                    continue
                r = self.p.parse(line)
                if r.seq is not None and r.seq != self.seq:
                    continue  # an answer to an earlier query: never let it acknowledge this step
                if r.kind == need[0]:
                    need.pop(0)
                    last = r
                elif step.role == "hello":
                    continue  # start-up chatter (banner, boot messages, line noise)
                elif r.kind in ("error", "alarm"):
                    raise self.stop(f"{r.kind} {r.text!r} in reply to {text!r}")
                elif r.kind == "unknown":
                    raise self.stop(f"unexpected reply {r.text!r} to {text!r}; outcome unknown")
                elif r.kind == "banner":
                    raise self.stop(f"controller reset itself ({r.text!r}) during {text!r}")
                elif r.kind == "prompt" and "done" in need:
                    raise self.stop(f"prompt before completion of {text!r}")
                # anything else (messages, status, echo) is logged in the byte log only
        except Disconnected as e:
            raise self.stop(f"disconnected during {text!r}: {e}") from None
        self._j(False, event="cmd", pick=self.pick or None, n=self.seq, line=text, state="ok")
        self.in_flight = None
        return last, ""

    def _unprompted(self, r: Reply, before: str) -> None:
        """A line that arrived between commands: alarms and garbage stop us before we send."""
        if r.kind in ("error", "alarm", "unknown", "banner"):
            raise self.stop(f"unprompted {r.kind} {r.text!r} before {before!r}; not sent")

    def connect(self, confirm: Callable[[], bool] | None = None) -> None:
        """Hello, operator confirmation, homing (before any motion), then setup."""
        self.pick = ""
        try:
            self.link.drain(0.1)  # a banner or prompt from before we opened would pair wrongly
        except Disconnected as e:
            raise self.stop(f"disconnected before start: {e}") from None
        for s in self.p.hello():
            self.transact(s)
        if confirm is not None and not confirm():
            raise ArmFault("operator declined; nothing moved")
        for s in self.p.home():
            self.transact(s)
        self.homed = True
        self.pos = list(self.home_pos)
        for s in self.p.setup():
            self.transact(s)

    def run_job(self, job: str, picks: Sequence[Pick], skip: set[str] | None = None,
                image: str | None = None, unknown: set[str] | None = None) -> list[Pick]:
        """Run the picks in neither `skip` (done before) nor `unknown` (sent before and never
        done: a move of unknown outcome is not retried); returns the picks done. `image` (the
        look's name) goes into the journal's plan. Raises ArmFault on a fault."""
        if not self.homed:
            raise ArmFault("not homed: connect() first (homing is forgotten after a fault)")
        self.job, skip, unknown = job, skip or set(), unknown or set()
        self._j(False, event="pick", pick=None, state="planned", image=image,
                picks=[p.summary() for p in picks])
        done = []
        self.done_ids = []
        for p in picks:
            if p.id in skip:
                self.say(f"arm: {p.id} already done (journal); not repeated")
                continue
            if p.id in unknown:
                self.say(f"arm: {p.id} left out: its outcome is unknown (journal); not retried")
                continue
            self._hold()  # held before a pick journals itself sent: none left
            self.pick = p.id
            self._j(False, event="pick", pick=p.id, state="sent", label=p.label)
            *body, last = p.moves
            for m in body:
                self._move(m)
            self._j(False, event="pick", pick=p.id, state="acknowledged", label=p.label)
            self._move(last)
            self._j(event="pick", pick=p.id, state="done", label=p.label, bin=p.bin)
            done.append(p)
            self.done_ids.append(p.id)
            self.pick = self.step = ""  # between picks none is in flight (a fault names none)
        self.pick = self.step = ""
        return done

    def jog(self, xyz: Sequence[float], speed: float) -> None:
        """One move to `xyz` at `speed`, waited for (the hand-eye page's jog). The caller checks
        the limits first, as the planner's picks are checked."""
        if not self.homed:
            raise ArmFault("not homed: connect() first (homing is forgotten after a fault)")
        self.pick = self.step = ""
        self._move(Move("jog", "move", *(float(v) for v in xyz), speed=float(speed)))
        self._move(Move("jog", "wait"))

    def _hold(self) -> None:
        """The console's gate: it may hold here, or raise the operator's abort. That abort goes
        through `stop`, so the protocol's stop is sent whichever thread gets there first: an
        Abort pressed between two moves would otherwise end the job (and close the port)
        before the Abort's own thread sent it."""
        if self.gate is None:
            return
        try:
            self.gate()
        except ArmFault as e:
            raise self.stop(str(e)) from None

    def _move(self, m) -> None:
        self._hold()
        if self.fault:  # aborted while held
            raise ArmFault(self.fault)
        self.step = m.name
        for s in self.p.steps(m, self.pos):
            self.transact(s)
            if s.role == "grip" and s.move is not None and s.move.close is not None:
                self.gripper = "closed" if s.move.close else "open"
            if s.role == "move" and s.move is not None and s.move.kind == "move":
                for i, v in enumerate((s.move.x, s.move.y, s.move.z)):
                    if v is not None:
                        self.pos[i] = v
