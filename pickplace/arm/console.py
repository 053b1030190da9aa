"""The cell console: one arm run from elsewhere (the studio's Cell page), with deploy's safety.

A `Console` holds the cell's layout, its model and its source, and runs each job in a worker
thread through the same `Cell` as `deploy` (its run folder, journal, byte log and summary.json,
so `deploy resume=true` can take over). Other threads ask it to pause (the move in flight
finishes, then the runner holds before the next), to resume, to abort (the protocol's stop at
once, the fault latched, the move in flight of unknown outcome and never retried) and to home;
and read its state and what the view shows (the look's frame, detections, picks, the one in
progress). After a fault or an abort the next Start resumes the journal (resume=true), as
deploy would be told to. A real port is confirmed by whoever starts it (the page's dialog), as
deploy's `yes=`; nothing here asks on a terminal.
"""

from __future__ import annotations

import dataclasses
import statistics
import threading
import time
from collections import Counter
from typing import Any

import numpy as np

from pickplace.arm import journal as jr
from pickplace.arm.cell import Cell, Faulted, Options, Session, open_arm
from pickplace.arm.feed import Feed, feed_for
from pickplace.arm.layout import Layout
from pickplace.arm.runner import ArmFault, Runner
from pickplace.errors import UserError

ABORTED = "aborted by the operator"


class Busy(RuntimeError):
    """A request the console's state does not allow now (start while running, say)."""


class Console:
    """One arm; `start`, `pause`, `resume`, `abort`, `home` from any thread; `state()`."""

    def __init__(self, layout: Layout, predictor, source: str, opts: Options,
                 split: str | None = None, frames: int = 1, tail: int = 12):
        self.lay, self.predictor, self.source, self.opts = layout, predictor, str(source), opts
        self.bench = layout.bench()  # the simulator behind arm=sim, else None
        self.real = self.bench is None
        self.feed: Feed = feed_for(self.source, predictor, split)  # the user's errors, now
        self.frames, self.tail = frames, tail
        self.lock = threading.RLock()
        self.hold = threading.Event()  # set: run; clear: the runner holds before its next move
        self.hold.set()
        self.status = "idle"  # idle | running | paused | done | fault
        self.fault: str | None = None
        self.aborted = False
        self.resume_next = False  # the last run stopped: the next Start resumes its journal
        self.worker: threading.Thread | None = None
        self.cell: Cell | None = None
        self.runner_: Runner | None = None
        self.what = ""  # "job" | "home": what the worker is doing
        self.look: dict[str, Any] = {}  # the look shown: name, frame, dets, picks
        self.summary: dict | None = None
        self._journal: tuple[tuple, list[dict]] = ((), [])  # (size, mtime) -> its records
        self.jogging: Session | None = None  # the hand-eye page's open session
        self.calibration: str | None = None  # a calibration file the Calibrate page wrote
        self.ws = None  # where a pixel lies in cm (arm/workspace.py)
        if predictor is not None:
            from pickplace.arm.workspace import CellWorkspace

            self.ws = CellWorkspace(predictor, opts.workspace_given, self.real is False,
                                    "studio")
        self.jog_lock = threading.Lock()

    # ---- what other threads ask ---------------------------------------------------------

    def confirm_question(self) -> str | None:
        """What a real port must be confirmed with, or None (the sim, or `yes=true`)."""
        if not self.real or self.opts.yes:
            return None
        return f"about to home and move the arm on {self.lay.arm['port']}"

    def start(self, continuous: bool = False, confirmed: bool = False) -> None:
        """One job on the current frame, or (`continuous`) every job the source has left."""
        with self.lock:
            self._idle_or_raise()
            if self.confirm_question() and not confirmed:
                raise PermissionError(self.confirm_question())
            todo, stream = self.feed.jobs(continuous, self.frames)
            self._go("job", lambda: self._job(todo, stream))

    def home(self, confirmed: bool = False) -> None:
        with self.lock:
            self._idle_or_raise()
            if self.confirm_question() and not confirmed:
                raise PermissionError(self.confirm_question())
            self._go("home", self._home)

    # ---- hand-eye: a session held open to jog the arm -------------------------------------

    def jog_open(self, confirmed: bool = False) -> None:
        """Connect and home for jogging (the hand-eye page); Start and Home wait until it closes."""
        with self.lock:
            self._idle_or_raise()
            if self.confirm_question() and not confirmed:
                raise PermissionError(self.confirm_question())
            self.status, self.what, self.fault, self.aborted = "running", "jog", None, False
        # The session lives in a thread of its own until it is closed: the simulated controller
        # dies with the thread that started it (Linux's parent-death signal is per thread), and
        # a web server's request threads come and go.
        ready, got, end = threading.Event(), {}, threading.Event()

        def hold() -> None:
            try:
                got["s"] = self._session(self.opts.out / "sim" / "handeye.state.json")
            except BaseException as e:  # said by the caller
                got["e"] = e
                return
            finally:
                ready.set()
            end.wait()
            got["s"].close()

        t = threading.Thread(target=hold, name="cell-jog", daemon=True)
        t.start()
        ready.wait()
        if "e" in got:
            with self.lock:
                self.status, self.fault = "fault", str(got["e"])
            raise got["e"]
        self._jog_end = (end, t)
        with self.lock:
            self.jogging = got["s"]

    def jog_to(self, xyz) -> list[float]:
        """Move to `xyz` (mm) once the limits allow it; the arm's position after."""
        from pickplace.arm.limits import LimitError, check_point

        s = self.jogging
        if s is None:
            raise Busy("connect the arm for jogging first")
        try:
            check_point(self.lay.limits, "jog", xyz)
        except LimitError as e:
            raise ValueError(f"{e}; not sent") from None
        speed = min(float(self.lay.arm["speed"]), float(self.lay.arm["speed_cap"]))
        with self.jog_lock:  # one jog at a time: a second click waits for the first move
            try:
                s.runner.jog(xyz, speed)
            except ArmFault as e:
                self._jog_close(str(e))
                raise
        return list(s.runner.pos)

    def jog_close(self, fault: str | None = None) -> None:
        """Hang up the jogging session, once no jog is in flight."""
        with self.jog_lock:
            self._jog_close(fault)

    def _jog_close(self, fault: str | None) -> None:
        with self.lock:
            s, self.jogging = self.jogging, None
            if s is None:
                return
            self.status, self.fault = ("fault", fault) if fault else ("idle", None)
            if self.aborted:
                self.status, self.fault = "fault", ABORTED
        end, t = self._jog_end
        end.set()  # the session's thread hangs up
        t.join(10)

    def pause(self) -> None:
        with self.lock:
            if self.status != "running" or self.what != "job":
                raise Busy(f"nothing to pause: the cell is {self.status}")
            self.hold.clear()

    def resume(self) -> None:
        with self.lock:
            if self.hold.is_set():
                raise Busy(f"nothing to resume: the cell is {self.status}")
            self.hold.set()

    def abort(self) -> bool:
        """Stop whatever moves now (a job, a homing, a jog, a connect for jogging); False when
        nothing was running."""
        with self.lock:
            jog = self.jogging
            busy = self.worker is not None and self.worker.is_alive()
            if jog is None and not busy and not (self.what == "jog" and self.status == "running"):
                return False
            self.aborted = True
            self.hold.set()  # a held runner wakes to find the fault
            r = self.runner_
        if r is not None:
            r.interrupt(ABORTED)  # outside the lock: it writes to the port
        if jog is not None:
            self.jog_close(fault=ABORTED)  # once the jog in flight has ended (interrupted)
        return True

    def wait(self, timeout: float | None = None) -> bool:
        """Until the worker ends (tests, shutdown); False on timeout."""
        w = self.worker
        if w is not None:
            w.join(timeout)
        return w is None or not w.is_alive()

    # ---- what the cell calls (the `watch` of Cell and Session) ------------------------------

    def runner(self, r: Runner) -> None:
        """A session's runner, before it homes: the console's gate goes in."""
        with self.lock:
            if self.aborted:
                raise ArmFault(ABORTED)
            self.runner_ = r
        r.gate = self._gate

    def looked(self, name: str, job: str, frame: np.ndarray | None, dets: list[dict],
               picks: list) -> None:
        with self.lock:
            self.look = {"name": name, "job": job, "frame": frame, "dets": dets, "picks": picks}

    def _gate(self) -> None:
        if not self.hold.is_set():
            with self.lock:
                self.status = "paused"
            self.hold.wait()
            with self.lock:
                if not self.aborted:
                    self.status = "running"
        if self.aborted:
            raise ArmFault(ABORTED)

    # ---- the worker -----------------------------------------------------------------------

    def _idle_or_raise(self) -> None:
        if self.jogging is not None or (self.what == "jog" and self.status == "running"):
            raise Busy("the arm is held for jogging (hand-eye): close that first")
        if self.worker is not None and self.worker.is_alive():
            raise Busy(f"the cell is {self.status}: abort it or wait for it to end")

    def _go(self, what: str, fn) -> None:
        self.status, self.what, self.fault, self.aborted = "running", what, None, False
        self.summary, self.runner_ = None, None
        self.hold.set()
        self.feed.want_preview(False)  # the model is the job's now

        def work():
            try:
                fn()
                end, fault = "done", None
            except (Faulted, ArmFault, UserError) as e:
                end, fault = "fault", str(e)
            except Exception as e:  # the page must say it: a dead worker says nothing
                end, fault = "fault", f"{type(e).__name__}: {e}"
            with self.lock:
                if self.aborted:
                    end, fault = "fault", ABORTED
                self.status, self.fault = end, fault
                # a job that stopped resumes its journal next time (homing alone has none)
                if what == "job":
                    self.resume_next = end == "fault"
                    if end == "fault":  # the next Start resumes the still that stopped
                        self.feed.again()

        self.worker = threading.Thread(target=work, name=f"cell-{what}", daemon=True)
        self.worker.start()

    def _job(self, todo, stream: bool) -> None:
        # confirmed by whoever pressed Start; `yes` stays the user's (it alone replays a pick of
        # unknown outcome, which a Start after an Abort must never do)
        opts = dataclasses.replace(self.opts, resume=self.opts.resume or self.resume_next,
                                   confirmed=True)
        lay = self.lay
        cell = Cell(lay.arm, lay.transform, lay.limits, lay.heights, opts, self.predictor,
                    self.bench)
        cell.watch = self
        if self.ws is not None:
            cell.workspace = self.ws  # one for the console's life: a calibration written stays
        self.cell = cell
        self.summary = cell.run(todo, stream, self.feed.skipped)

    def _home(self) -> None:
        self._session(self.opts.out / "sim" / "home.state.json").close()

    def _session(self, state) -> Session:
        """A session of its own (jog, home): the real arm's port, or a fresh sim writing
        `state`."""
        port, stop = ((open_arm(self.lay.arm, True), None) if self.real
                      else self.bench.controller(state, None))
        return Session(self.lay.arm, self.opts, None, port, stop, watch=self)

    # ---- the workspace: where a pixel lies in cm -----------------------------------------

    def use_calibration(self, path: str) -> None:
        """From now on the cell's pixels -> cm come from the calibration file `path` (the
        Calibrate page has just written it)."""
        if self.predictor is not None:
            from pickplace.vision.calibration import read_calibration
            from pickplace.vision.locate import WorkspaceSpec

            cal = read_calibration(path)
            self.predictor.set_workspace(WorkspaceSpec(cal.px_per_cm, calibration=cal))
            self.ws.chosen, self.ws.source = True, f"the calibration {path}"
            print(f"studio: workspace: {path} ({cal.px_per_cm:.2f} px/cm at the frame centre), "
                  "written on the Calibrate page")
        with self.lock:
            self.calibration = path

    def calibration_in_use(self) -> dict:
        """What the Cell page says of the workspace: its scale (or file) and where it came from."""
        if self.predictor is None:
            if self.source.endswith(".jsonl"):
                return {"source": "detections", "text": "the detections file's own cm (no model)"}
            return {"source": None, "file": self.calibration,
                    "text": "no model (weights=): nothing to place" + (
                        f"; {self.calibration} is ready for one" if self.calibration else "")}
        from pickplace.arm.workspace import describe

        ws = self.predictor.ws
        return {"source": self.ws.source, "px_per_cm": ws.px_per_cm,
                "file": self.calibration, "text": f"{describe(ws)} from {self.ws.source}"}

    # ---- what the page reads --------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """The API's `GET /api/cell/state` (the names are contracts)."""
        recs = self.records()
        states = jr.furthest(recs)
        planned = {(r.get("job"), p.get("id")) for r in recs if r.get("state") == "planned"
                   and r.get("pick") is None for p in r.get("picks", [])}
        bins = Counter(r.get("label") for r in recs
                       if r.get("event") == "pick" and r.get("state") == "done")
        with self.lock:
            r, cell, look = self.runner_, self.cell, self.look
            lat = list(cell.latencies) if cell is not None else []
            out = {
                "state": self.status, "doing": self.what if self.status != "idle" else None,
                "pause_requested": not self.hold.is_set() and self.status == "running",
                # from the run folder's journal: a resumed run counts what it took over
                "picks_done": sum(1 for k in planned if states.get(k) == "done"),
                "picks_planned": len(planned),
                "job": look.get("name"),
                "pick": r.pick or None if r is not None else None,
                "arm": {"position": list(r.pos) if r is not None else None,
                        "gripper": r.gripper if r is not None else None,
                        "homed": bool(r.homed) if r is not None else False,
                        "alarm": r.fault if r is not None else None,
                        "in_flight": r.in_flight if r is not None else None,
                        "port": self.lay.arm["port"], "protocol": self.lay.arm["protocol"]},
                "fault": self.fault,
                "resume": self._how_to_resume() if self.status == "fault" else None,
                "bins": dict(bins),
                "latency_ms": lat[-1] if lat else None,
                "latency_ms_median": statistics.median(lat) if lat else None,
                "source": self.source, "out": str(self.opts.out),
                "confirm": self.confirm_question(),
                "calibration": self.calibration_in_use(),
                "summary": {k: v for k, v in self.summary.items() if k != "line"}
                if self.summary else None,
                "summary_line": self.summary.get("line") if self.summary else None,
            }
        out["journal_tail"] = [tail_line(r) for r in recs[-self.tail:]]
        return out

    def records(self) -> list[dict]:
        """The run folder's journal, read again only when it changed."""
        p = self.opts.out / "journal.jsonl"
        try:
            st = p.stat()
            key = (st.st_size, st.st_mtime_ns)
        except OSError:
            return []
        if key != self._journal[0]:
            self._journal = (key, jr.read(p))
        return self._journal[1]

    def _how_to_resume(self) -> str:
        return ("Start resumes this run's journal: picks done are not repeated, one of unknown "
                "outcome is looked at again or left out, never replayed; or on a terminal: "
                f"python -m pickplace.deploy source={self.source} out={self.opts.out} "
                "resume=true")

    def view(self) -> dict[str, Any]:
        """What the live view draws now: the look's frame (or the source's current one), its
        detections and picks, those done and the one in flight."""
        with self.lock:
            look, r = dict(self.look), self.runner_
            idle = self.status != "running"
        self.feed.want_preview(idle)  # a stream detects live between jobs, not during one
        live = self.feed.current()
        if not look or (live is not None and self.feed.stream and idle):
            look = {"name": self.feed.name(), "frame": live, "dets": [], "picks": []}
        done = jr.done_picks(self.records(), look["job"]) if look.get("job") else set()
        if look.get("dets") == [] and self.feed.preview() is not None and not look.get("job"):
            look["dets"] = self.feed.preview()  # a JSONL's, or a stream's live detections
        return {**look, "done": done, "active": r.pick or None if r is not None else None,
                "tool_px": self._tool_px(r, look.get("frame"))}

    def _tool_px(self, r, frame) -> tuple[float, float] | None:
        """Where the cell thinks the tool is, in the frame: its last acknowledged xy through the
        transform and the workspace, back to pixels (None when unknown)."""
        if r is None or frame is None or self.predictor is None or None in r.pos[:2]:
            return None
        from pickplace.vision.locate import cm_to_frame

        try:
            return cm_to_frame(self.predictor.ws, frame.shape, self.lay.transform.to_ws(r.pos))
        except Exception:  # a frame of another size than the calibration's: not drawn
            return None


def tail_line(r: dict) -> str:
    """A journal record as a short line: time, event, pick, state, and the command or reason."""
    t = time.strftime("%H:%M:%S", time.localtime(r.get("t", 0)))
    what = r.get("line") if r.get("event") == "cmd" else r.get("reason") or ""
    return " ".join(str(v) for v in (t, r.get("event"), r.get("pick") or "",
                                     r.get("state") or "", what) if v != "")
