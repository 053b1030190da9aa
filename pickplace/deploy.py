"""`python -m pickplace.deploy weights=DIR source=IMAGE|FOLDER|CAMERA_INDEX|VIDEO|DETECTIONS.jsonl
arm=sim|grbl|acl|uarm [arm.port=...] [dry_run=true] [resume=true] [yes=true]`

Frame -> detections (the torch-free Predictor) -> plan (transform, bins, heights, speed cap) ->
limits check of every target -> the arm through pyserial. `arm=sim` starts the simulated
controller behind a pty and drives it through the same serial code as a real port; at the end
it says how many objects went to which bin and checks that against the simulator's final state.
"""

from __future__ import annotations

import json
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pickplace.arm import journal as jr
from pickplace.arm.limits import LimitError, Limits, check, check_point
from pickplace.arm.planner import FitError, Heights, Transform, fit, job_id, plan
from pickplace.arm.protocols import NAMES, make_protocol
from pickplace.arm.runner import ArmFault, Runner
from pickplace.arm.sim.process import SimProcess, scene_objects, score, truth_for, write_scene
from pickplace.arm.transport import Disconnected, Link, open_port
from pickplace.atomic import write_file
from pickplace.cli import hydra_main
from pickplace.errors import UserError

VIDEO = {".mp4", ".avi", ".mkv", ".mov", ".m4v", ".mpg", ".webm"}


def transform_from(t: dict) -> Transform:
    if t.get("points_ws_cm") is not None or t.get("points_arm") is not None:
        try:
            tr, rms = fit(t["points_ws_cm"] or [], t["points_arm"] or [])
        except FitError as e:
            raise UserError(f"arm.transform: {e}") from None
        print(f"deploy: transform fitted from {len(t['points_arm'])} pairs, rms {rms:.2f} mm")
        return tr
    return Transform(tuple(t["offset"]), float(t["rotation_deg"]), float(t["scale"]),
                     bool(t["mirror"]))


def limits_from(arm: dict) -> Limits:
    lim = arm["limits"]
    reach = tuple(lim["reach"]) if lim.get("reach") is not None else None
    return Limits(tuple(lim["x"]), tuple(lim["y"]), tuple(lim["z"]), reach,
                  float(arm["speed_cap"]))


def settings_for(arm: dict) -> dict:
    s = arm.get("settings") or {}
    return dict(s.get(arm["protocol"], {})) if arm["protocol"] in s else {}


def frames(cfg: DictConfig, predictor) -> Iterator[tuple[str, Callable]]:
    """(name, get) per job; get() -> (perf_counter when the frame was in hand, detections).

    Getting the frame is left to the caller so that it happens after the arm is connected and
    homed: the frame-to-first-command time then holds no set-up.
    """
    src = str(cfg.source)
    p = Path(src).expanduser()
    if p.suffix == ".jsonl":
        from pickplace.detections import read_jsonl

        for rec in read_jsonl(p):
            yield rec["image"], lambda rec=rec: (time.perf_counter(), rec["detections"])
        return
    if predictor is None:
        raise UserError("weights=DIR (an export folder) is required unless source= is a .jsonl")
    if src.isdigit() or p.suffix.lower() in VIDEO:
        import cv2

        if not src.isdigit() and not p.is_file():
            raise FileNotFoundError(f"source={src}: no such video file")
        cap = cv2.VideoCapture(int(src) if src.isdigit() else str(p))
        if not cap.isOpened():
            raise UserError(f"source={src}: cannot open this camera or video")
        def grab(k: int):
            ok, bgr = cap.read()
            if not ok:
                raise UserError(f"source={src}: frame {k} could not be read")
            t = time.perf_counter()
            return t, predictor.frame(bgr)

        try:
            for k in range(int(cfg.frames)):
                if k and not cap.grab():  # a video ended: no more jobs
                    return
                yield f"{src}#frame{k}", lambda k=k: grab(k)
        finally:
            cap.release()
        return
    from pickplace.data.sources import list_source
    from pickplace.vision.image import read_image

    files, _, _ = list_source(src, cfg.split)
    def load(f: Path):
        try:
            bgr = read_image(f)
        except ValueError as e:
            raise UserError(str(e)) from None
        t = time.perf_counter()
        return t, predictor.frame(bgr)

    for f in files:
        yield str(f), lambda f=f: load(f)


def print_plan(picks, protocol, home) -> None:
    pos = list(home)
    n = 0
    for p in picks:
        print(f"  {p.id} {p.label} at {p.source_cm[0]:.2f},{p.source_cm[1]:.2f} cm -> "
              f"pick {p.target[0]:.1f},{p.target[1]:.1f},{p.target[2]:.1f} -> bin "
              f"{','.join(f'{v:.0f}' for v in p.bin)}")
        for m in p.moves:
            for s in protocol.steps(m, pos):
                print(f"      {s.line}")
                n += 1
            if m.kind == "move":
                pos = [v if v is not None else pos[i] for i, v in enumerate((m.x, m.y, m.z))]
    print(f"deploy: dry run: {len(picks)} picks, {n} commands; nothing sent")


class Session:
    """A connection to one controller (a sim process, or a real port): hello, confirm, home."""

    def __init__(self, cfg: DictConfig, arm: dict, journal, state: Path | None, scene):
        self.arm, self.sim, self.link = arm, None, None
        protocol = make_protocol(arm["protocol"], settings_for(arm))
        url = arm["port"]
        if url != "sim" and not cfg["yes"] and not ask(url):  # before a byte goes out
            raise UserError("the operator declined; nothing was sent")
        if url == "sim":
            self.sim = SimProcess(arm["protocol"], state, scene, arm)
            url = self.sim.url
        try:
            port = open_port(url, arm["baud"], arm["parity"])
            self.link = Link(port, Path(cfg.out) / "bytes.log")
        except Disconnected as e:
            self.close()
            raise UserError(f"arm.port={arm['port']}: {e}") from None
        self.runner = Runner(self.link, protocol, journal, arm["home"], int(arm["query_retries"]))
        try:
            self.runner.connect()
        except ArmFault:
            self.close()
            raise

    def close(self) -> dict | None:
        if self.link:
            self.link.close()
        return self.sim.stop() if self.sim else None


def ask(port: str) -> bool:
    try:
        ans = input(f"deploy: about to home and move the arm on {port}; type 'yes' to go on: ")
    except EOFError:
        raise UserError(
            "a real port needs confirmation: run it in a terminal or pass yes=true"
        ) from None
    return ans.strip().lower() in ("y", "yes")


def run(cfg: DictConfig) -> None:
    if cfg.source is None:
        raise UserError("source=IMAGE|FOLDER|CAMERA_INDEX|VIDEO|FILE.jsonl is required")
    passes = cfg.passes
    if isinstance(passes, bool) or not isinstance(passes, int) or passes < 1:
        raise UserError(f"passes={passes!r}: a whole number of looks >= 1")
    arm: dict[str, Any] = OmegaConf.to_container(cfg.arm, resolve=True)
    if arm["protocol"] not in NAMES:
        raise UserError(f"arm.protocol={arm['protocol']!r}: choose one of {', '.join(NAMES)}")
    if arm["port"] == "sim" and arm["protocol"] not in ("grbl", "acl"):
        raise UserError(f"arm.protocol={arm['protocol']}: the simulator speaks grbl and acl")
    try:
        make_protocol(arm["protocol"], settings_for(arm))
    except (TypeError, ValueError) as e:
        raise UserError(f"arm.settings.{arm['protocol']}: {e}") from None
    transform, limits = transform_from(arm["transform"]), limits_from(arm)
    heights = Heights(**{k: float(v) for k, v in arm["heights"].items()})
    try:
        check_point(limits, "arm.home", arm["home"])
        for lab, b in arm["bins"].items():
            check_point(limits, f"arm.bins.{lab}", b)
    except LimitError as e:
        raise UserError(str(e)) from None
    predictor = None
    if not str(cfg.source).endswith(".jsonl"):
        from pickplace.runtime.load import predictor_from

        predictor = predictor_from(cfg) if cfg.weights is not None else None
        if predictor is not None:  # a first inference is slow (allocations): not on a live frame
            predictor.frame(np.full((64, 64, 3), 255, np.uint8))
            predictor.classify(np.ones((32, 32), np.float32), [(0, 0, 20, 20)])
    out = Path(cfg.out)
    is_sim = arm["port"] == "sim"
    stream = str(cfg.source).isdigit() or Path(str(cfg.source)).suffix.lower() in VIDEO
    journal, records = None, []
    if not cfg.dry_run:
        out.mkdir(parents=True, exist_ok=True)
        jpath = out / "journal.jsonl"
        if cfg.resume:
            records = jr.read(jpath)
        elif jpath.exists():
            jpath.rename(out / f"journal.{time.strftime('%Y%m%d-%H%M%S')}.jsonl")
        journal = jr.Journal(jpath)
    session, totals, latencies, sims = None, Counter(), [], []

    def do_job(name: str, t_frame: float, dets: list[dict]) -> list:
        """Plan, check and run one frame's picks on the open session; the picks done."""
        nonlocal session
        picks, skipped = plan(dets, transform, arm["bins"], heights, arm["speed"],
                              arm["speed_cap"], arm["slow_share"], cfg.min_score)
        try:
            check(picks, limits, arm["home"])
        except LimitError as e:
            raise UserError(f"{name}: {e}") from None
        job = job_id(name, picks)
        print(f"deploy: {name}: {len(dets)} detections, {len(picks)} picks"
              + (f" ({len(skipped)} skipped: {skipped[0]}...)" if skipped else "")
              + f", job {job}")
        if cfg.dry_run:
            print_plan(picks, make_protocol(arm["protocol"], settings_for(arm)), arm["home"])
            return []
        session.runner.first_move_t = None
        skip = jr.done_picks(records, job)
        try:
            done = session.runner.run_job(job, picks, skip)
        except ArmFault as e:
            fin = session.close()
            session = None  # closed: the `finally` below must not close and report it again
            n_done = len(jr.done_picks(jr.read(out / "journal.jsonl"), job))
            print(f"deploy: fault: {e}; {n_done} of {len(picks)} picks of {name} done "
                  f"(journal {out / 'journal.jsonl'}); fix the cause, then resume=true",
                  file=sys.stderr)
            if fin is not None:
                print(f"deploy: sim state {fin.get('counts')}", file=sys.stderr)
            raise SystemExit(3) from None
        if session.runner.first_move_t is not None and done:
            latencies.append(1000 * (session.runner.first_move_t - t_frame))
        for p in done:
            totals[p.label] += 1
        lat = f", frame to first command {latencies[-1]:.1f} ms" if done else ""
        print(f"deploy: {name}: {len(done)} picks done" + (f", {len(skip)} were done before"
              if skip else "") + lat + ": " + (", ".join(
                  f"{k} {v}" for k, v in sorted(Counter(p.label for p in done).items()))
                  or "nothing to move"))
        return done

    try:
        for name, get in frames(cfg, predictor):
            state = out / "sim" / f"{Path(name).stem if not stream else 'stream'}.state.json"
            scene = None
            if session is None and not cfg.dry_run:
                scene = sim_scene(cfg, arm, name, transform, heights, state) if is_sim else None
                session = Session(cfg, arm, journal, state, scene)
            t_frame, dets = get()
            done = do_job(name, t_frame, dets)
            if cfg.dry_run or not is_sim or stream:
                continue
            fin = session.close()
            session = None
            # Look again: the sim camera re-renders the scene without what the arm took away.
            cam = sim_camera(name, scene) if passes > 1 and predictor is not None else None
            for k in range(2, passes + 1 if cam is not None else 2):
                again = next_pass(name, k, fin, cam, done)
                if again is None:
                    break
                session = Session(cfg, arm, journal, state, state)  # the world goes on
                done = do_job(f"{name}#pass{k}", time.perf_counter(), predictor.frame(again))
                fin = session.close()
                session = None
            sims.append(report_sim(name, fin, arm["bins"]))
    finally:
        if session is not None:
            fin = session.close()
            if is_sim and fin is not None:
                sims.append(report_sim("stream", fin, arm["bins"]))
        if journal:
            journal.close()
    if cfg.dry_run:
        return
    summary = summarize(totals, latencies, sims)
    write_file(out / "summary.json", json.dumps(summary, indent=1).encode())
    print(summary["line"])


def sim_camera(name: str, scene: Path | None):
    """(camera, starting scene) for looking again at `name`, or None when it cannot be shown."""
    from pickplace.arm.sim.camera import Camera

    cam = Camera.for_image(name) if scene is not None else None
    if cam is None:
        print(f"deploy: {name}: no synthetic scene for the sim camera to re-render; one pass")
        return None
    return cam, json.loads(scene.read_text())


def next_pass(name: str, k: int, fin: dict | None, cam, done: list):
    """The scene as the sim camera sees it before pass `k`, or None when there is no need."""
    from pickplace.arm.sim.camera import still_in_place

    if not done or fin is None:
        return None  # the last look moved nothing: another would see the same
    camera, start = cam
    keep, moved = still_in_place(fin, start, Path(name).stem)
    if moved:
        print(f"deploy: {name}: {len(moved)} part(s) dropped off their place and not in a bin "
              f"({moved[0]}...): the sim camera cannot show them; no pass {k}")
        return None
    if not keep:
        return None
    print(f"deploy: {name}: pass {k}: looking again at the {len(keep)} part(s) left")
    return camera.capture(keep)


def sim_scene(cfg, arm, name: str, transform, heights, state: Path) -> Path | None:
    """The sim's world: a previous state when resuming, else the ground truth of the scene."""
    if cfg.resume and state.is_file():
        return state
    truth = None
    if cfg.scene == "auto":
        truth = truth_for(name)
    elif cfg.scene:
        p = Path(cfg.scene)
        if not p.is_file():
            raise FileNotFoundError(f"scene={cfg.scene}: no such file")
        truth = json.loads(p.read_text())["objects"]
    if truth is None:
        print(f"deploy: {name}: no ground truth for the sim (scene=); it holds no objects")
        return None
    objs = scene_objects(truth, transform, heights.pick_z, Path(name).stem)
    return write_scene(state.with_name(state.name.replace(".state", ".scene")), objs,
                       arm["bins"], arm)


def report_sim(name: str, state: dict | None, bins) -> dict:
    if state is None:
        print(f"deploy: {name}: the simulator left no state file")
        return {}
    s = score(state, bins)
    print(f"deploy: {name}: sim final state {dict(sorted(s['counts'].items()))}; "
          f"{s['right']}/{s['present']} objects in the right bin, {s['wrong']} wrong, "
          f"{s['left']} left on the table")
    return s


def summarize(totals: Counter, latencies: list[float], sims: list[dict]) -> dict:
    lat = sorted(latencies)
    med = lat[len(lat) // 2] if lat else None
    present = sum(s.get("present", 0) for s in sims)
    right = sum(s.get("right", 0) for s in sims)
    line = "deploy: done: " + (", ".join(f"{v} {k} -> bin {k}" for k, v in sorted(totals.items()))
                                or "nothing moved")
    if med is not None:
        line += f"; frame to first command median {med:.1f} ms"
    if present:
        line += f"; sim: {right}/{present} objects in the right bin ({100 * right / present:.1f} %)"
    return {"picks_by_label": dict(totals), "first_command_ms_median": med,
            "sim_present": present, "sim_right": right,
            "sim_right_share": right / present if present else None, "line": line}


def main() -> None:
    hydra_main("deploy", run, "deploy")


if __name__ == "__main__":
    main()
