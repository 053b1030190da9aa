"""The cell: an arm (the simulated controller, or a real one on a port) sorting what it is shown.

A session is one connection: the sim process (or the port), the protocol, the runner; hello,
confirmation, homing. A job is one frame's picks: planned, limits-checked, run and journalled.
On `arm=sim` a still image is a table of its own: a session per image whose world is the scene's
ground truth, looked at again by the sim camera after each job (`passes`), then scored. A stream
(a video or a camera) and a real port keep one session for all their jobs. The summary says what
went where and, on the sim, how much of it is in the right bin.
"""

from __future__ import annotations

import json
import sys
import time
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pickplace.arm import journal as jr
from pickplace.arm import looks
from pickplace.arm.limits import LimitError, Limits, check
from pickplace.arm.planner import Heights, Transform, job_id, plan
from pickplace.arm.protocols import Protocol, make_protocol
from pickplace.arm.runner import ArmFault, Runner
from pickplace.arm.sim.process import SimProcess, scene_objects, score, truth_for, write_scene
from pickplace.arm.source import Job
from pickplace.arm.transport import Disconnected, Link, open_port
from pickplace.arm.types import Pick
from pickplace.atomic import write_file
from pickplace.errors import UserError


@dataclass(frozen=True)
class Options:
    """What a run asks of the cell beyond the arm's own settings."""

    out: Path  # journal.jsonl, bytes.log, sim/ and summary.json
    passes: int = 1  # looks at a synthetic still on the sim (1: once)
    min_score: float = 0.0  # detections below it stay on the table
    dry_run: bool = False  # print the plan and its wire commands; open nothing
    resume: bool = False  # continue the journal: a pick journalled done is not repeated
    yes: bool = False  # a real port moves without asking first
    scene: str | None = "auto"  # the sim's ground truth: auto (the scene's meta), a file, or None
    record: bool = False  # record.png / record.mp4 of every look and the bins (arm/record.py)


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


class Session:
    """A connection to one controller (a sim process, or a real port): hello, confirm, home."""

    def __init__(self, arm: Mapping, opts: Options, journal, state: Path, scene: Path | None):
        self.sim, self.link = None, None
        url = arm["port"]
        if url != "sim" and not opts.yes and not ask(url):  # before a byte goes out
            raise UserError("the operator declined; nothing was sent")
        if url == "sim":
            self.sim = SimProcess(arm["protocol"], state, scene, arm)
            url = self.sim.url
        try:
            port = open_port(url, arm["baud"], arm["parity"])
            self.link = Link(port, opts.out / "bytes.log")
        except Disconnected as e:
            self.close()
            raise UserError(f"arm.port={arm['port']}: {e}") from None
        protocol = make_protocol(arm["protocol"], settings_for(arm))
        self.runner = Runner(self.link, protocol, journal, arm["home"], int(arm["query_retries"]))
        try:
            self.runner.connect()
        except ArmFault:
            self.close()
            raise

    def close(self) -> dict | None:
        """Hang up; the sim's final state when it was the sim."""
        if self.link:
            self.link.close()
        return self.sim.stop() if self.sim else None


class Cell:
    """The arm, its layout (transform, limits, heights, bins) and a run's options; `run` sorts."""

    def __init__(self, arm: Mapping[str, Any], transform: Transform, limits: Limits,
                 heights: Heights, opts: Options, predictor=None):
        self.arm, self.transform, self.limits, self.heights = arm, transform, limits, heights
        self.o, self.predictor = opts, predictor
        self.is_sim = arm["port"] == "sim"
        self.session: Session | None = None
        self.journal, self.records = None, []
        self.totals: Counter = Counter()
        self.left: Counter = Counter()  # detections left on the table (a frame's last look)
        self.last_left: Counter = Counter()
        self.latencies: list[float] = []
        self.sims: list[dict] = []
        self.rec = None  # a dry run records nothing, as it writes nothing
        if opts.record and not opts.dry_run:
            from pickplace.arm.record import Recorder

            self.rec = Recorder(opts.out, arm["bins"])

    @property
    def journal_path(self) -> Path:
        return self.o.out / "journal.jsonl"

    def protocol(self) -> Protocol:
        return make_protocol(self.arm["protocol"], settings_for(self.arm))

    def run(self, jobs: Iterable[Job], stream: bool = False) -> dict | None:
        """Do every job; the summary (also written to summary.json), or None for a dry run."""
        if not self.o.dry_run:
            self.o.out.mkdir(parents=True, exist_ok=True)
            if self.o.resume:
                self.records = jr.read(self.journal_path)
            elif self.journal_path.exists():
                stamp = time.strftime("%Y%m%d-%H%M%S")
                self.journal_path.rename(self.o.out / f"journal.{stamp}.jsonl")
            self.journal = jr.Journal(self.journal_path)
        try:
            for name, get in jobs:
                if not self.look(name, get, stream):
                    break
            if self.session is not None:  # a stream's (or a real port's) one session ends
                fin = self.hang_up()
                if self.is_sim:
                    self.sims.append(report_sim("stream", fin, self.arm["bins"]))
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
        s = summarize(self.totals, self.latencies, self.sims, self.left)
        write_file(self.o.out / "summary.json", json.dumps(s, indent=1).encode())
        print(s["line"])
        if self.rec is not None:
            self.rec.finish(s, self.sims)
        return s

    def look(self, name: str, get, stream: bool) -> bool:
        """One frame's job and, for a still on the sim, the looks again; False: no frame left."""
        state = self.o.out / "sim" / f"{'stream' if stream else Path(name).stem}.state.json"
        scene = None
        if self.session is None and not self.o.dry_run:
            scene = self.world(name, state) if self.is_sim else None
            self.connect(state, scene)
        got = get()
        if got is None:
            print(f"deploy: {name}: no frame to read: the stream ended")
            return False
        done = self.job(name, *got)
        if self.o.dry_run or not self.is_sim or stream:
            self.left.update(self.last_left)
            return True
        fin = self.hang_up()
        # Look again: the sim camera re-renders the scene without what the arm took away.
        can = self.o.passes > 1 and self.predictor is not None
        cam = looks.camera_for(name, scene) if can else None
        for k in range(2, self.o.passes + 1 if cam is not None else 2):
            again = looks.next_look(name, k, fin, cam, done)
            if again is None:
                break
            self.connect(state, state)  # the world goes on
            done = self.job(f"{name}#pass{k}", time.perf_counter(),
                            self.predictor.frame(again), again)
            fin = self.hang_up()
        self.left.update(self.last_left)  # what the last look left behind
        self.sims.append(report_sim(name, fin, self.arm["bins"]))
        return True

    def connect(self, state: Path, scene: Path | None) -> None:
        try:
            self.session = Session(self.arm, self.o, self.journal, state, scene)
        except ArmFault as e:
            print(f"deploy: fault: {e}; no pick was started (journal {self.journal_path}); "
                  "fix the cause and run again", file=sys.stderr)
            raise Faulted(str(e)) from None

    def hang_up(self) -> dict | None:
        """Close the session, if one is open; the sim's final state."""
        s, self.session = self.session, None
        return s.close() if s is not None else None

    def job(self, name: str, t_frame: float, dets: list[dict], frame=None) -> list[Pick]:
        """Plan, check and run one frame's picks on the open session; the picks done. `frame`
        (the image, only when recording or looking again) goes to the record."""
        a = self.arm
        picks, skipped = plan(dets, self.transform, a["bins"], self.heights, a["speed"],
                              a["speed_cap"], a["slow_share"], self.o.min_score,
                              bool(a.get("orient", True)), self.limits.a,
                              float(a.get("home_yaw", 0.0)))
        try:
            check(picks, self.limits, a["home"])
        except LimitError as e:
            raise UserError(f"{name}: {e}") from None
        job = job_id(name, picks)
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
        try:
            done = runner.run_job(job, picks, skip)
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

    def world(self, name: str, state: Path) -> Path | None:
        """The sim's world: a previous state when resuming, else the ground truth of the scene."""
        if self.o.resume and state.is_file():
            return state
        truth, scene = None, self.o.scene
        if scene == "auto":  # the physics world also wants each part's size and angle
            truth = truth_for(name, shapes=self.arm.get("world") == "physics")
        elif scene:
            p = Path(scene)
            if not p.is_file():
                raise FileNotFoundError(f"scene={scene}: no such file")
            truth = json.loads(p.read_text())["objects"]
        if truth is None:
            print(f"deploy: {name}: no ground truth for the sim (scene=); it holds no objects")
            return None
        objs = scene_objects(truth, self.transform, self.heights.pick_z, Path(name).stem)
        return write_scene(state.with_name(state.name.replace(".state", ".scene")), objs,
                           self.arm["bins"], self.arm)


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


def report_sim(name: str, state: dict | None, bins) -> dict:
    if state is None:
        print(f"deploy: {name}: the simulator left no state file")
        return {}
    s = score(state, bins)
    s["truth"] = bool(state.get("objects"))  # a sim without ground truth holds no objects
    counts = dict(sorted(s["counts"].items()))
    if not s["truth"]:
        print(f"deploy: {name}: sim final state {counts}; it held no objects (no ground truth), "
              "so the sorting is not scored")
        return s
    print(f"deploy: {name}: sim final state {counts}; "
          f"{s['right']}/{s['present']} objects in the right bin, {s['wrong']} wrong, "
          f"{s['left']} left on the table")
    return s


def summarize(totals: Counter, latencies: list[float], sims: list[dict],
              left: Counter | None = None) -> dict:
    left = left or Counter()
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
        line += f", {others - others_binned}/{others} unsorted parts (OTHER) left out of the bins"
    blind = sum(1 for s in sims if s.get("truth") is False)
    if blind:
        line += ("; sim: no ground truth" + (f" for {blind} of {len(sims)} scenes"
                                             if blind < len(sims) else "") + ", not scored")
    return {"picks_by_label": dict(totals), "first_command_ms_median": med,
            "sim_present": present, "sim_right": right,
            "sim_right_share": right / present if present else None,
            "sim_without_truth": blind,
            "left_on_table": n_left, "left_by_label": {str(k): v for k, v in left.items()},
            "sim_others": others, "sim_others_in_bins": others_binned,
            "sim_others_left_share": (others - others_binned) / others if others else None,
            "line": line}
