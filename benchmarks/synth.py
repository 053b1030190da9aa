"""How long the default synthetic dataset takes to make (target: under 30 s here).

    .venv/bin/python benchmarks/synth.py [--repeats 3]

Prints the median wall time of building + writing the default dataset into a temp folder.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from pickplace.data.synth import SynthConfig, build, write


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cfg = SynthConfig()
    times = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            write(cfg, build(cfg), Path(d) / "ds")
            times.append(time.perf_counter() - t0)
    print(
        f"synth default dataset (312 + 104 OTHER train photos, 32 scenes of 448 objects + 96 "
        f"OTHER distractors): "
        f"median {statistics.median(times):.2f} s over {len(times)} runs "
        f"(min {min(times):.2f}, max {max(times):.2f}); target < 30 s"
    )


if __name__ == "__main__":
    main()
