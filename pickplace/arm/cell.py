"""The cell: an arm (the simulated controller, or a real one on a port) sorting what it is shown.

A session is one connection: the sim process (or the port), the protocol, the runner; hello,
confirmation, homing. A job is one frame's picks: planned, limits-checked, run and journalled.
On `arm=sim` a still image is a table of its own: a session per image whose world is the scene's
ground truth, looked at again by the sim camera after each job (`passes`), then scored. A stream
(a video or a camera) and a real port keep one session for all their jobs. The summary says what
went where and, on the sim, how much of it is in the right bin.

Nothing is written before the first session can start: a real port is confirmed and opened
first, so that a user's mistake (a port that cannot be opened, a declined confirmation, a source
with no readable frame) leaves the run folder exactly as it was. A resumed run says which picks
have an unknown outcome (sent, never done: the part may be in the gripper, in a bin or on the
floor) and never replays one from the old plan unless told (`yes`): on the sim with a synthetic
still it looks again first (the sim camera) and plans from what is on the table now.
"""

from __future__ import annotations

import json
import re
import sys
import time
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pickplace.arm import journal as jr
from pickplace.arm.limits import LimitError, Limits, check
from pickplace.arm.planner import Heights, Transform, jaws_pick, job_id, plan
from pickplace.arm.protocols import Protocol, make_protocol
from pickplace.arm.runner import ArmFault, Runner
from pickplace.arm.source import Job
from pickplace.arm.transport import Disconnected, Link, open_port
from pickplace.arm.types import Pick
from pickplace.atomic import write_file
from pickplace.errors import UserError


@dataclass(frozen=True)
class Options:
    """What a run asks of the cell beyond the arm's own settings: configs/cell/default.yaml's
    keys, which say each one (made by layout.options_from), and what the caller found."""

    out: Path  # journal.jsonl, bytes.log, sim/ and summary.json
    passes: int  # looks at a synthetic still on the sim (1: once)
    min_score: float  # detections below it stay on the table
    dry_run: bool  # print the plan and its wire commands; open nothing
    resume: bool  # continue the journal: a pick journalled done is not repeated
    yes: bool  # a real port moves without asking first
    scene: str | None  # the sim's ground truth: auto (the scene's meta), a file, or None
    record: bool  # record.png / record.mp4 of every look and the bins (arm/record.py)
    truth: tuple | None = None  # scene='s objects, read (and checked) before anything opens
    workspace_given: bool = False  # workspace= or workspace.calibration= chosen: the cell keeps it
    confirmed: bool = False  # a real port was confirmed by the caller (the Cell page's dialog);
    #   unlike `yes` it never replays a pick of unknown outcome


class Faulted(ArmFault):
    """The arm stopped; the cell has said why and how to go on (deploy exits with status 3)."""


def settings_for(arm: Mapping[str, Any]) -> dict:
    """The settings of the arm's protocol (`arm.settings.<protocol>`), or none."""
    s = arm.get("settings") or {}
    return dict(s.get(arm["protocol"]) or {})


def ask(port: str) -> bool:
    try:
        ans = input(f"deploy: about to home and move the arm on {port}; type 'yes' to go on: ")
    except EOFError:
        raise UserError(
            "a real port needs confirmation: run it in a terminal or pass yes=true"
        ) from None
    return ans.strip().lower() in ("y", "yes")


def open_arm(arm: Mapping[str, Any], yes: bool):
    """A real arm's port, confirmed first (opening a port can reset a board); UserError when the
    operator declines or it cannot be opened. The cell calls it before it writes anything."""
    url = arm["port"]
    if not yes and not ask(url):  # before a byte goes out
        raise UserError("the operator declined; nothing was sent")
    try:
        return open_port(url, arm["baud"], arm["parity"])
    except Disconnected as e:  # pyserial names the port twice: the reason once is enough
        why = re.sub(r"^\[Errno \d+\] could not open port [^:]*: ", "",
                     str(e).removeprefix(f"cannot open {url}: "))
        raise UserError(f"arm.port={url}: cannot open it ({why})") from None


class Session:
    """A connection to one controller on `port` (a real one, opened and confirmed by
    `open_arm`, or a simulated one a bench started, with its `stop`): hello, home."""

    def __init__(self, arm: Mapping, opts: Options, journal, port, stop=None, watch=None):
        self.stop, self.link = stop, None
        try:  # whatever stops hello or homing (a fault, a Ctrl-C, an unwritable bytes.log)
            self.link = Link(port, opts.out / "bytes.log")  # hangs up and ends a simulated one
            protocol = make_protocol(arm["protocol"], settings_for(arm))
            self.runner = Runner(self.link, protocol, journal, arm["home"],
                                 int(arm["query_retries"]))
            if watch is not None:  # the console: its pause gate and its abort, before homing
                watch.runner(self.runner)
            self.runner.connect()
        except BaseException:
            if self.link is None:
                port.close()
            self.close()
            raise

    def close(self) -> dict | None:
        """Hang up; a simulated controller's final state."""
        if self.link:
            self.link.close()
        return self.stop() if self.stop else None


class Cell:
    """The arm, its layout (transform, limits, heights, bins) and a run's options; `run` sorts.
    `bench` is the simulator behind the run (arm/sim/bench.py: its controllers, worlds, looks
    again and scores), or None for a real arm on its port."""

    def __init__(self, arm: Mapping[str, Any], transform: Transform, limits: Limits,
                 heights: Heights, opts: Options, predictor=None, bench=None):
        self.arm, self.transform, self.limits, self.heights = arm, transform, limits, heights
        self.o, self.predictor, self.bench = opts, predictor, bench
        self.is_sim = bench is not None
        self.session: Session | None = None
        self.journal, self.records = None, []
        self.unknown: dict[tuple[str, str], dict] = {}  # (job, pick) of unknown outcome
        self.emptied: set[tuple[str, str]] = set()  # (job, pick) whose jaws a resume opened
        self.replayed: set[tuple[str, str]] = set()  # those yes=true replayed
        self.skipped: list[str] = []  # frames that could not be read (the source's list)
        self.totals: Counter = Counter()
        self.left: Counter = Counter()  # detections left on the table (a frame's last look)
        self.last_left: Counter = Counter()
        self.latencies: list[float] = []
        self.sims: list[dict] = []
        self.watch = None  # the console (arm/console.py): told of each session and look
        # where a pixel lies in cm: the cell's camera, not the export's (arm/workspace.py)
        self.workspace = None
        if predictor is not None:
            from pickplace.arm.layout import check_bins, model_classes
            from pickplace.arm.workspace import CellWorkspace

            for line in check_bins(arm["bins"], model_classes(predictor)):
                print(f"deploy: {line}")
            self.workspace = CellWorkspace(predictor, opts.workspace_given, self.is_sim)
        self.rec = None  # a dry run records nothing, as it writes nothing
        if opts.record and not opts.dry_run:
            from pickplace.arm.record import Recorder

            self.rec = Recorder(opts.out, arm["bins"])

    @property
    def journal_path(self) -> Path:
        return self.o.out / "journal.jsonl"

    def protocol(self) -> Protocol:
        return make_protocol(self.arm["protocol"], settings_for(self.arm))

    def run(self, jobs: Iterable[Job], stream: bool = False,
            skipped: list[str] | None = None) -> dict | None:
        """Do every job; the summary (also written to summary.json), or None for a dry run.
        `skipped` is the list the source adds each unreadable frame to (see source.jobs)."""
        if skipped is not None:
            self.skipped = skipped
        try:
            for name, get in jobs:
                if not self.look(name, get, stream):
                    break
            if self.session is not None:  # a stream's (or a real port's) one session ends
                fin = self.hang_up()
                if self.is_sim:
                    self.sims.append(self.bench.report("stream", fin))
        except Faulted as e:
            if self.rec is not None:  # a run that stopped is the one most worth watching
                self.rec.finish({"fault": str(e)}, self.sims)
            raise
        finally:
            self.hang_up()  # after an error: closed, not reported
            if self.journal:
                self.journal.close()
        if self.o.dry_run:
            return None
        if self.journal is None:  # no job at all (a library caller's empty list): the summary
            self.begin()
            self.journal.close()
        s = summarize(self.totals, self.latencies, self.sims, self.left, self.skipped,
                      self.unknown_counts())
        write_file(self.o.out / "summary.json", json.dumps(s, indent=1).encode())
        print(s["line"])
        if self.rec is not None:
            self.rec.finish(s, self.sims)
        return s

    def begin(self) -> None:
        """The run folder and its journal, once the first session can start (a fresh run's old
        journal is kept under its time); resuming, the old journal's picks of unknown outcome."""
        if self.journal is not None:
            return
        self.o.out.mkdir(parents=True, exist_ok=True)
        if self.o.resume:
            self.records = jr.read(self.journal_path)
            self.unknown = jr.unknown_picks(self.records)
            for u in self.unknown.values():
                print(f"deploy: resume: {unknown_line(u)}")
        elif self.journal_path.exists():
            stamp = time.strftime("%Y%m%d-%H%M%S")
            self.journal_path.rename(self.o.out / f"journal.{stamp}.jsonl")
        self.journal = jr.Journal(self.journal_path)

    def look(self, name: str, get, stream: bool) -> bool:
        """One frame's job and, for a still on the sim, the looks again; False: no frame left."""
        state = self.o.out / "sim" / f"{'stream' if stream else Path(name).stem}.state.json"
        scene = None
        if self.session is None and not self.o.dry_run:
            scene = self.open_session(name, state, stream)
        still = self.is_sim and not (self.o.dry_run or stream)  # a still on the sim
        cam = self.camera(name, state, scene) if still else None  # before the frame's clock
        if self.workspace is not None:
            self.workspace.look(name, stream)
        got = get()
        if got is None:
            print(f"deploy: {name}: no frame to read: the stream ended")
            return False
        if not still:
            self.job(name, *got)
            self.left.update(self.last_left)
            return True
        fresh = self.look_again(name, state, cam)
        if fresh is not None:  # a pick of unknown outcome: plan from the table as it is now
            done = self.job(f"{name}#resume", time.perf_counter(), self.predictor.frame(fresh),
                            fresh)
        else:
            done = self.job(name, *got)
        fin = self.hang_up()
        # Look again: the sim camera re-renders the scene without what the arm took away.
        for k in range(2, self.o.passes + 1 if cam is not None else 2):
            again = self.bench.next_look(name, k, fin, cam, done)
            if again is None:
                break
            self.connect(state, state)  # the world goes on
            done = self.job(f"{name}#pass{k}", time.perf_counter(),
                            self.predictor.frame(again), again)
            fin = self.hang_up()
        self.left.update(self.last_left)  # what the last look left behind
        self.sims.append(self.bench.report(name, fin))
        return True

    def open_session(self, name: str, state: Path, stream: bool) -> Path | None:
        """The first session of an image (or of the run): a real port is confirmed and opened
        before the run folder is touched, so that a port that cannot be opened leaves it be.
        The sim's world (see `world`)."""
        port = None if self.is_sim else open_arm(self.arm, self.o.yes or self.o.confirmed)
        try:
            self.begin()
            if stream and self.unknown:
                print(f"deploy: resume: a stream's frames are fresh looks: the "
                      f"{len(self.unknown)} pick(s) of unknown outcome are not replayed")
            scene = (self.bench.world(name, state, self.o.resume, self.o.scene, self.o.truth)
                     if self.is_sim else None)
        except BaseException:
            if port is not None:
                port.close()
            raise
        self.connect(state, scene, port)
        self.empty_jaws(name, stream)
        return scene

    def empty_jaws(self, name: str, stream: bool) -> None:
        """Resuming after a pick that closed the jaws and never opened them: before anything
        else, carry what they may hold to that pick's bin and open them there (its place half,
        not a retry of its grip). Empty jaws open over a bin, which moves nothing; a part left
        in them would be dropped on the next pick's target and gripped again."""
        held = [u for u in (self.unknown.values() if stream or not self.is_sim
                            else self.stale(name)) if u.get("may_hold") and u.get("bin")]
        if not held or ((u := held[-1])["job"], u["pick"]) in self.emptied:  # one part at most
            return
        self.emptied.add((u["job"], u["pick"]))
        a = self.arm
        pick = jaws_pick(u, self.heights, a["speed"], a["speed_cap"], a["slow_share"])
        try:
            check([pick], self.limits, a["home"])
        except LimitError as e:
            raise UserError(f"{name}: emptying the jaws: {e}") from None
        print(f"deploy: resume: the jaws may still hold {u['pick']}'s part ({u['label']}): "
              f"opening them over its bin first")
        try:
            self.session.runner.run_job(f"{u['job']}#jaws", [pick], image=name)
        except ArmFault as e:
            self.hang_up()
            print(f"deploy: fault: {e} while emptying the jaws; nothing else was sent "
                  f"(journal {self.journal_path})", file=sys.stderr)
            raise Faulted(str(e)) from None

    def camera(self, name: str, state: Path, scene: Path | None):
        """The sim camera for looking at still `name` again (passes, or a resume that needs a
        fresh look), or None."""
        if self.predictor is None or not (self.o.passes > 1 or self.stale(name)):
            return None
        return self.bench.camera(name, state, scene)

    def stale(self, name: str) -> list[dict]:
        """The picks of unknown outcome of the looks at image `name` (its passes included)."""
        return [u for u in self.unknown.values()
                if u.get("image") and u["image"].split("#")[0] == name]

    def look_again(self, name: str, state: Path, cam) -> np.ndarray | None:
        """Resuming an image whose last look left a pick of unknown outcome: the sim camera's
        view of the table now (from the sim's last state), or None when it cannot be shown (the
        job then leaves those picks out, see `job`)."""
        if not self.o.resume or cam is None or not state.is_file() or not self.stale(name):
            return None
        return self.bench.resume_look(name, state, cam)

    def connect(self, state: Path, scene: Path | None, port=None) -> None:
        """A session on `port` (a real arm's, opened) or, on the sim, a fresh controller
        starting from `scene`."""
        stop = None
        if port is None:
            port, stop = self.bench.controller(state, scene)
        try:
            self.session = Session(self.arm, self.o, self.journal, port, stop, self.watch)
        except ArmFault as e:
            print(f"deploy: fault: {e}; no pick was started (journal {self.journal_path}); "
                  "fix the cause and run again", file=sys.stderr)
            raise Faulted(str(e)) from None

    def hang_up(self) -> dict | None:
        """Close the session, if one is open; the sim's final state."""
        s, self.session = self.session, None
        return s.close() if s is not None else None

    def unknown_counts(self) -> dict[str, int]:
        return {"found": len(self.unknown), "replayed": len(self.replayed),
                "left_out": len(self.unknown) - len(self.replayed)}

    def of_unknown(self, name: str, job: str) -> set[str]:
        """This job's picks of unknown outcome that are not to run: all of them, unless yes=true
        replays them (said, and counted)."""
        ids = sorted(p for j, p in self.unknown if j == job)
        if not ids:
            return set()
        if self.o.yes:
            print(f"deploy: {name}: replaying {', '.join(ids)} of unknown outcome from the old "
                  "plan (yes=true)")
            self.replayed |= {(job, p) for p in ids}
            return set()
        print(f"deploy: {name}: {', '.join(ids)} of unknown outcome left out (its part may have "
              "moved; yes=true replays it from this plan)")
        return set(ids)

    def job(self, name: str, t_frame: float, dets: list[dict], frame=None) -> list[Pick]:
        """Plan, check and run one frame's picks on the open session; the picks done. `frame`
        (the image, only when recording or looking again) goes to the record."""
        a = self.arm
        picks, skipped = plan(dets, self.transform, a["bins"], self.heights, a["speed"],
                              a["speed_cap"], a["slow_share"], self.o.min_score,
                              bool(a.get("orient", True)), self.limits.a,
                              float(a["home_yaw"]), a["carry_yaw"])
        try:
            check(picks, self.limits, a["home"])
        except LimitError as e:
            raise UserError(f"{name}: {e}") from None
        job = job_id(name, picks)
        if self.watch is not None:
            self.watch.looked(name, job, frame, dets, picks)
        # Left on the table: OTHER (rejected as neither class) and any label without a bin.
        self.last_left = Counter(d.get("label") for d in dets) - Counter(p.label for p in picks)
        print(f"deploy: {name}: {len(dets)} detections, {len(picks)} picks"
              + (f" ({len(skipped)} skipped: {skipped[0]}...)" if skipped else "")
              + f", job {job}")
        if self.o.dry_run:
            print_plan(picks, self.protocol(), a["home"])
            return []
        runner = self.session.runner
        runner.first_move_t = None
        skip = jr.done_picks(self.records, job)
        leave = self.of_unknown(name, job)
        try:
            done = runner.run_job(job, picks, skip, image=name, unknown=leave)
        except ArmFault as e:
            fin = self.hang_up()
            ids = jr.done_picks(jr.read(self.journal_path), job)
            n_done = len(ids)
            if self.rec is not None:  # the look that faulted: what was planned, what got done
                self.rec.look(name, frame, dets, picks, ids)
            print(f"deploy: fault: {e}; {n_done} of {len(picks)} picks of {name} done "
                  f"(journal {self.journal_path}); fix the cause, then resume=true",
                  file=sys.stderr)
            if fin is not None:
                print(f"deploy: sim state {fin.get('counts')}", file=sys.stderr)
            raise Faulted(str(e)) from None
        if runner.first_move_t is not None and done:
            self.latencies.append(1000 * (runner.first_move_t - t_frame))
        for p in done:
            self.totals[p.label] += 1
        lat = f", frame to first command {self.latencies[-1]:.1f} ms" if done else ""
        print(f"deploy: {name}: {len(done)} picks done" + (f", {len(skip)} were done before"
              if skip else "") + lat + ": " + (", ".join(
                  f"{k} {v}" for k, v in sorted(Counter(p.label for p in done).items()))
                  or "nothing to move"))
        if self.rec is not None:  # a pick done before a resume is in its bin too
            self.rec.look(name, frame, dets, picks, {p.id for p in done} | set(skip))
        return done


def unknown_line(u: Mapping[str, Any]) -> str:
    """One pick of unknown outcome: job, pick, label, where it was and how far it got."""
    where = ""
    if u.get("source_cm") is not None:
        where = f" at {u['source_cm'][0]:.2f},{u['source_cm'][1]:.2f} cm"
    if u.get("target") is not None:
        where += f" (arm {u['target'][0]:.1f},{u['target'][1]:.1f})"
    last = f"; its last command sent: {u['last']!r}" if u.get("last") else ""
    return (f"pick {u['pick']} ({u.get('label')}) of job {u['job']}"
            + (f" ({u['image']})" if u.get("image") else "")
            + f"{where}: outcome unknown ({u['state']}, never done){last}")


def print_plan(picks: list[Pick], protocol: Protocol, home) -> None:
    pos = list(home)
    n = 0
    for p in picks:
        print(f"  {p.id} {p.label} at {p.source_cm[0]:.2f},{p.source_cm[1]:.2f} cm -> "
              f"pick {p.target[0]:.1f},{p.target[1]:.1f},{p.target[2]:.1f}"
              + (f" yaw {p.yaw:.1f}" if p.yaw is not None else "") + " -> bin "
              f"{','.join(f'{v:.0f}' for v in p.bin)}")
        for m in p.moves:
            for s in protocol.steps(m, pos):
                print(f"      {s.line}")
                n += 1
            if m.kind == "move":
                pos = [v if v is not None else pos[i] for i, v in enumerate((m.x, m.y, m.z))]
    print(f"deploy: dry run: {len(picks)} picks, {n} commands; nothing sent")


def summarize(totals: Counter, latencies: list[float], sims: list[dict],
              left: Counter | None = None, skipped: list[str] | None = None,
              unknown: Mapping[str, int] | None = None) -> dict:
    """The run's summary (summary.json) and its one line. `skipped`: the frames that could not
    be read; `unknown`: the resumed picks of unknown outcome (found, replayed, left_out)."""
    left, skipped = left or Counter(), list(skipped or [])
    unknown = {"found": 0, "replayed": 0, "left_out": 0, **(unknown or {})}
    lat = sorted(latencies)
    med = lat[len(lat) // 2] if lat else None
    present = sum(s.get("present", 0) for s in sims)
    right = sum(s.get("right", 0) for s in sims)
    line = "deploy: done: " + (", ".join(f"{v} {k} -> bin {k}" for k, v in sorted(totals.items()))
                                or "nothing moved")
    n_left = sum(left.values())
    if n_left:
        line += f"; {n_left} left on the table (" + ", ".join(
            f"{k} {v}" for k, v in sorted(left.items(), key=lambda kv: str(kv[0]))) + ")"
    if med is not None:
        line += f"; frame to first command median {med:.1f} ms"
    others = sum(s.get("others", 0) for s in sims)
    others_binned = sum(s.get("others_in_bins", 0) for s in sims)
    if present:
        line += f"; sim: {right}/{present} objects in the right bin ({100 * right / present:.1f} %)"
    if others:
        line += (f", {others - others_binned}/{others} unsorted parts (OTHER or a class with no "
                 "bin) left out of the bins")
    blind = sum(1 for s in sims if s.get("truth") is False)
    if blind:
        line += ("; sim: no ground truth" + (f" for {blind} of {len(sims)} scenes"
                                             if blind < len(sims) else "") + ", not scored")
    if unknown["left_out"]:
        line += f"; {_n(unknown['left_out'], 'pick')} of unknown outcome left out (resume)"
    if unknown["replayed"]:
        line += f"; {_n(unknown['replayed'], 'pick')} of unknown outcome replayed (yes=true)"
    if skipped:
        line += (f"; {_n(len(skipped), 'frame')} skipped, unreadable: " + ", ".join(skipped[:3])
                 + (", ..." if len(skipped) > 3 else ""))
    return {"picks_by_label": dict(totals), "first_command_ms_median": med,
            "skipped": skipped, "unknown_outcome": unknown["found"],
            "unknown_left_out": unknown["left_out"], "unknown_replayed": unknown["replayed"],
            "sim_present": present, "sim_right": right,
            "sim_right_share": right / present if present else None,
            "sim_without_truth": blind,
            "left_on_table": n_left, "left_by_label": {str(k): v for k, v in left.items()},
            "sim_others": others, "sim_others_in_bins": others_binned,
            "sim_others_left_share": (others - others_binned) / others if others else None,
            "line": line}


def _n(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"
