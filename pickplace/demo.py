"""`make demo`: the main job on the built-in default, end to end, with a short summary at the end.

synthetic workspace -> train the paper's MLP (5-fold CV + final model) -> export to
checkpoints/demo -> predict on the synthetic scenes -> evaluate (the paper's Table 2) -> classify
and evaluate the scenes' label boxes (the classifier alone) -> sort
one scene with the simulated arm over a pty, through the same serial code as a real port.
Each stage runs through its real command line, exactly as a user would type it, so the demo is
also a smoke test of the commands the README documents.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from pickplace.atomic import write_file
from pickplace.evaluation.flow import flow_summary

DATA = Path("data/synthetic")
RUN = Path("experiments/runs/demo")
EXPORT = Path("checkpoints/demo")
PRED = Path("experiments/demo/scenes.jsonl")
EVAL = Path("experiments/demo/scenes_eval")
LABELS = Path("experiments/demo/labels.jsonl")  # label boxes classified: the classifier alone
LABELS_EVAL = Path("experiments/demo/labels_eval")
SCENE = DATA / "images" / "scenes" / "scene_000.jpg"
SORT = Path("experiments/demo/arm")
SUMMARY = Path("experiments/results/demo.md")  # the summary as the docs and the README show it


def stage(title: str, *args: str) -> float:
    """Run `python -m args...`, echoing its output; stop the demo if it fails."""
    print(f"\n== {title}: python -m {' '.join(args)}", flush=True)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", *args])
    if r.returncode != 0:
        raise SystemExit(f"demo: stage '{title}' failed (exit {r.returncode})")
    return time.perf_counter() - t0


def main() -> None:
    t0 = time.perf_counter()
    t = {
        "data": stage("synthetic workspace", "pickplace.data.synth", f"out={DATA}"),
        "preview": stage("preview pictures", "pickplace.data.preview", f"root={DATA}",
                         f"out={DATA}/preview"),
        "train": stage("train (5-fold CV + final model)", "pickplace.train", "model=mlp",
                       "hidden=25", f"hydra.run.dir={RUN}", "progress=false"),
        "export": stage("export", "pickplace.export", f"run={RUN}", f"out={EXPORT}"),
        "predict": stage("predict the scenes", "pickplace.predict", f"weights={EXPORT}",
                         f"source={DATA}", "split=scenes", f"out={PRED}", "save_images=true"),
        "evaluate": stage("evaluate (Table 2)", "pickplace.evaluate", f"predictions={PRED}",
                          f"source={DATA}", "split=scenes", f"out={EVAL}"),
        "labels": stage("classify the label boxes", "pickplace.predict", f"weights={EXPORT}",
                        f"source={DATA}", "split=scenes", "detector=labels", f"out={LABELS}"),
        "labels_eval": stage("evaluate the label boxes", "pickplace.evaluate",
                             f"predictions={LABELS}", f"source={DATA}", "split=scenes",
                             f"out={LABELS_EVAL}"),
        "sort": stage("sort a scene with the simulated arm", "pickplace.deploy",
                      f"weights={EXPORT}", f"source={SCENE}", "arm=sim", f"out={SORT}"),
    }
    at = {"data": DATA, "run": RUN, "export": EXPORT, "pred": PRED, "eval": EVAL,
          "labels_eval": LABELS_EVAL, "scene": SCENE, "sort": SORT}
    lines = flow_summary(at, t, time.perf_counter() - t0)
    print("\n" + "\n".join(lines))
    # the README's copy of it is checked against this file (tests/test_readme.py)
    write_file(SUMMARY, (f"*`make demo`'s summary ({os.cpu_count()} cores):*\n\n```text\n"
                         + "\n".join(lines) + "\n```\n").encode())


if __name__ == "__main__":
    main()
