"""How long the synthetic datasets take to make (targets here: look=paper < 30 s, look=tray < 60 s).

    .venv/bin/python benchmarks/synth.py [--repeats 3] [--look paper,tray]
        [--out experiments/results/synth.md]

Prints the median wall time of building + writing each look's default dataset into a temp folder
(look=tray makes its frames in worker processes: one per core, at most 8), and writes the table.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from pickplace.data.synth import build, write
from pickplace.data.synth.settings import look_config

TARGET_S = {"paper": 30, "tray": 60}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--look", default="paper,tray", help="comma list of paper, tray")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] /
                    "experiments" / "results" / "synth.md", help="the markdown table")
    args = ap.parse_args()
    rows = []
    for look in args.look.split(","):
        cfg = look_config(look)
        times = []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as d:
                t0 = time.perf_counter()
                write(cfg, build(cfg), Path(d) / "ds")
                times.append(time.perf_counter() - t0)
        other = cfg.n_train_other
        print(
            f"synth look={look} ({cfg.n_train} train + {other} OTHER, {cfg.n_scenes} scenes of "
            f"{cfg.n_scene_objects} objects + {cfg.distractors_per_scene} distractors each; "
            f"{os.cpu_count()} cores): median {statistics.median(times):.2f} s over {len(times)} "
            f"runs (min {min(times):.2f}, max {max(times):.2f}); target < {TARGET_S[look]} s"
        )
        rows.append(f"| `look={look}` | {cfg.n_train} train + {other} OTHER; {cfg.n_scenes} "
                    f"scenes, {cfg.n_scene_objects} parts in all + {cfg.distractors_per_scene} "
                    f"distractors a scene | {statistics.median(times):.1f} s |")
    from results import table
    from results import write as write_md

    caption = (f"`.venv/bin/python benchmarks/synth.py --repeats {args.repeats} --look "
               f"{args.look}` ({os.cpu_count()} cores, median of {args.repeats}):")
    write_md(args.out, table(caption, ["dataset", "what it holds", "build + write"], rows))


if __name__ == "__main__":
    main()
