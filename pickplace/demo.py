"""`make demo`: the main job on the built-in default, end to end, with a short summary at the end.

Each stage runs through its real command line, exactly as a user would type it, so the demo is also
a smoke test of the commands the README documents.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

DATA = Path("data/synthetic")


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
    times = {
        "data": stage("synthetic workspace", "pickplace.data.synth", f"out={DATA}"),
        "preview": stage(
            "preview pictures", "pickplace.data.preview", f"root={DATA}", f"out={DATA}/preview"
        ),
    }
    scenes = json.loads((DATA / "meta" / "scenes.json").read_text())
    train = json.loads((DATA / "meta" / "train.json").read_text())
    n_obj = sum(len(r["objects"]) for r in scenes["images"])
    print("\n== summary")
    print(
        f"  dataset     {DATA}: {len(train['images'])} training photos, "
        f"{len(scenes['images'])} scenes with {n_obj} objects ({times['data']:.1f} s)"
    )
    print(f"  pictures    {DATA}/preview/train_montage.png, {DATA}/preview/scene_annotated.png")
    print(f"  total       {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
