"""Deploy figures: frame-to-first-command latency (motion excluded, one core) and sorting accuracy.

1. Latency: synthetic 1280x720 frames through the demo export, planned, limits-checked and sent
   to the simulated controller (time_scale 0, so no motion time): the median time from a frame
   in hand to its first command written to the port. Target <= 20 ms.
2. Sorting: `python -m pickplace.deploy` on every synthetic scene with arm=sim; the share of the
   objects present that the simulator's final state puts into the right bin, with one look and
   with `passes=3` (the sim camera re-renders each scene without the parts taken, and the arm
   sorts again). Target >= 98 %.
   The same with ground-truth detections gives the ceiling the arm side allows.

Run: `taskset -c 0 .venv/bin/python benchmarks/deploy.py [--weights DIR]` (one core, as on the
robot PC).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from cell import truth_jsonl  # noqa: E402  (one ground-truth JSONL writer for both benchmarks)

from pickplace.arm.journal import Journal  # noqa: E402
from pickplace.arm.limits import Limits, check  # noqa: E402
from pickplace.arm.planner import Heights, Transform, plan  # noqa: E402
from pickplace.arm.protocols import make_protocol  # noqa: E402
from pickplace.arm.runner import Runner  # noqa: E402
from pickplace.arm.transport import Link, open_port  # noqa: E402
from pickplace.runtime.bundle import load_bundle  # noqa: E402
from pickplace.runtime.predictor import Predictor  # noqa: E402

DEMO, DATA = ROOT / "checkpoints" / "demo", ROOT / "data" / "synthetic"


def latency(weights: Path, n_frames: int = 32) -> float:
    pred = Predictor(load_bundle(weights, 1))
    scenes = sorted((DATA / "images" / "scenes").glob("*.jpg"))[:n_frames]
    frames = [cv2.resize(cv2.imread(str(p)), (1280, 720)) for p in scenes]
    pred.frame(frames[0])  # a first inference allocates: not a live frame
    tr = Transform((-150.0, 120.0), 0.0, 10.0 * 1134 / 1280)  # the frame was resized
    bins = {"CAP": (-250.0, 80.0, 40.0), "RES": (250.0, 80.0, 40.0)}
    lim = Limits((-300, 300), (60, 400), (-5, 200), (60, 420), 3000)
    tmp = Path(tempfile.mkdtemp())
    sim = subprocess.Popen([sys.executable, "-m", "pickplace.arm.sim", "--pty", "--state",
                            str(tmp / "st.json")], stdout=subprocess.PIPE, text=True)
    from pickplace.arm.sim.settings import sim_arm

    arm = sim_arm()  # deploy's arm=sim: its line settings
    out, link = [], None
    try:  # the controller ends with the benchmark, whatever stops it
        link = Link(open_port(sim.stdout.readline().split()[1], arm["baud"], arm["parity"]))
        r = Runner(link, make_protocol("grbl"), Journal(tmp / "j.jsonl"), (0, 150, 150),
                   say=lambda s: None)
        r.connect()
        for k, f in enumerate(frames):
            t0 = time.perf_counter()
            dets = pred.frame(f)
            picks, _ = plan(dets, tr, bins, Heights(80, 30, 2, 60), 3000, 3000)
            check(picks, lim, r.pos)
            r.first_move_t = None
            r.run_job(f"bench{k}", picks[:1])  # one pick: the latency is to its first command
            out.append(1000 * (r.first_move_t - t0))
    finally:
        if link is not None:
            link.close()
        sim.terminate()
        sim.wait(10)
    return float(np.median(out))


def sorting(source: str, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([sys.executable, "-m", "pickplace.deploy", f"source={source}",
                            f"out={tmp}", *extra], cwd=ROOT, capture_output=True, text=True)
        if r.returncode:
            raise SystemExit(f"deploy failed: {r.stderr.strip().splitlines()[-1]}")
        return json.loads((Path(tmp) / "summary.json").read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=Path, default=DEMO,
                    help="export folder (checkpoints/demo; `make cnn` writes checkpoints/cnn)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] /
                    "experiments" / "results" / "deploy.md", help="the markdown table")
    a = ap.parse_args()
    w = a.weights
    if not (w / "model.onnx").is_file():
        raise SystemExit(f"benchmarks/deploy.py: no {w}/model.onnx (`make demo` writes "
                         f"checkpoints/demo)")
    cores = len(os.sched_getaffinity(0))
    print(f"cores allowed: {cores}")
    ms = latency(w)
    print(f"frame to first command (1280x720, {w}, sim, motion excluded): median "
          f"{ms:.1f} ms (target <= 20 ms)")
    rows = [f"| frame to first arm command (1280x720, motion excluded), median | {ms:.1f} ms |"]
    for passes in (1, 3):  # one look, then the sim camera looking again after each job
        s = sorting(str(DATA), [f"weights={w}", f"passes={passes}"])
        others = (f"; {s['sim_others'] - s['sim_others_in_bins']}/{s['sim_others']} OTHER "
                  f"distractors in no bin = {100 * s['sim_others_left_share']:.1f} % "
                  "(target >= 95 %)" if s.get("sim_others") else "")
        print(f"sorting, {w} on {DATA} (arm=sim, passes={passes}): {s['sim_right']}/"
              f"{s['sim_present']} objects in the right bin = {100 * s['sim_right_share']:.1f} % "
              f"(target >= 98 %){others}; deploy's own median frame to first command "
              f"{s['first_command_ms_median']:.1f} ms")
        rows.append(f"| objects in the right bin, `passes={passes}` | {s['sim_right']}/"
                    f"{s['sim_present']} = {100 * s['sim_right_share']:.1f} % |")
        if s.get("sim_others"):
            rows.append(f"| OTHER distractors in no bin, `passes={passes}` | "
                        f"{s['sim_others'] - s['sim_others_in_bins']}/{s['sim_others']} = "
                        f"{100 * s['sim_others_left_share']:.1f} % |")
    with tempfile.TemporaryDirectory() as tmp:
        g = sorting(str(truth_jsonl(DATA, Path(tmp) / "truth.jsonl", angles=False)), [])
    print(f"sorting, ground-truth detections (the arm side alone): {g['sim_right']}/"
          f"{g['sim_present']} = {100 * g['sim_right_share']:.1f} %")
    rows.append(f"| objects in the right bin from true detections (the arm side alone) | "
                f"{g['sim_right']}/{g['sim_present']} = {100 * g['sim_right_share']:.1f} % |")
    from results import invocation, table, write

    write(a.out, table(f"`{invocation('deploy.py', w)}` ({cores} "
                       f"core{'s' * (cores > 1)}; the {DATA.relative_to(ROOT)} scenes on the "
                       "simulated arm, arm=sim, point world):", ["figure", "value"], rows))


if __name__ == "__main__":
    main()
