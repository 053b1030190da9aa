"""Heatnet over training seeds: each seed's row from the files `benchmarks/detect.py` wrote,
and their mean and spread.

    .venv/bin/python benchmarks/seeds.py [FILE ...] [--out experiments/results/detect_seeds.md]

One training says little: the seed moves the figures as much as a choice does. This reads the
heatnet rows (real held-out runs scored on the audit, and the tray scenes) of each file, one
file per seed (default: the default recipe's seed 0, 1 and 2), so the docs quote the mean
from a file a command wrote, not a sum done by hand.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from results import table, write

RESULTS = Path(__file__).resolve().parent.parent / "experiments" / "results"
SEEDS = ("detect_heatnet.md", "detect_init1.md", "detect_init2.md")
# (section heading's start, the row's start, the columns kept, by their header)
PICK = (
    ("## Real", "| 2: heatnet, scored on the audited", ("found %", "whole system %",
                                                         "CAP precision %", "RES precision %")),
    ("## Synthetic tray", "| 2: heatnet |", ("found %", "found on touching parts %",
                                             "CAP precision %", "RES precision %")),
)


def rows_of(text: str) -> list[dict[str, float]]:
    """Per PICK section, the heatnet row's kept columns as numbers."""
    out = []
    for section, start, keep in PICK:
        lines = text[text.index(section):].splitlines()
        header = next(ln for ln in lines if ln.startswith("| row |"))
        row = next(ln for ln in lines if ln.startswith(start))
        cells = dict(zip([c.strip() for c in header.split("|")[1:-1]],
                         [c.strip() for c in row.split("|")[1:-1]], strict=True))
        out.append({k: float(cells[k]) for k in keep})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, default=[RESULTS / s for s in SEEDS])
    ap.add_argument("--out", type=Path, default=RESULTS / "detect_seeds.md")
    args = ap.parse_args()
    per = {f: rows_of(f.read_text()) for f in args.files}
    parts = []
    for i, (_, _, keep) in enumerate(PICK):
        rows = [f"| {f.name} | " + " | ".join(f"{r[i][k]:.1f}" for k in keep) + " |"
                for f, r in per.items()]
        cols = [[r[i][k] for r in per.values()] for k in keep]
        rows.append("| **mean** | " + " | ".join(f"**{statistics.mean(c):.1f}**" for c in cols)
                    + " |")
        rows.append("| spread (max - min) | " + " | ".join(f"{max(c) - min(c):.1f}" for c in cols)
                    + " |")
        where = "real held-out runs, scored on the audit" if i == 0 else "synthetic tray scenes"
        parts.append(table(f"heatnet, {where}, one training per file", ["file", *keep], rows))
        print(f"{where}: " + ", ".join(f"{k} {statistics.mean(c):.1f}"
                                       for k, c in zip(keep, cols, strict=True)))
    names = " ".join(f.name for f in args.files)
    write(args.out, f"*`.venv/bin/python benchmarks/seeds.py` ({names}):*\n\n"
          + "\n".join(parts))


if __name__ == "__main__":
    main()
