"""What each audit of the shared frames changes in their labels, as `pickplace.data.bake` counts
it (`bake.changes`), and what the second look at the held-out runs added beyond the first.

    .venv/bin/python benchmarks/audit.py [--out experiments/results/audit.md]

Reads data/audits/partscounter.audit.json (the default audit) and partscounter.pass2.audit.json
against ../shared/data/partscounter's label files; trains and runs nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from results import ROOT, table, write

from pickplace.data.audit import read_audit
from pickplace.data.bake import changes

AUDITS = {"first pass (the default, `data=partscounter`)": "partscounter.audit.json",
          "first pass + the second look at the held-out runs (pass2)":
              "partscounter.pass2.audit.json"}
CLASSES = ("CAP", "RES", "OTHER")


def cells(c: dict) -> list[str]:
    """A row's cells: frames audited and changed, boxes added per class, relabelled, removed,
    junk regions."""
    def many(d: dict) -> str:
        return ", ".join(f"{k} {v}" for k, v in d.items()) or "—"

    return [str(c["frames_audited"]), str(c["frames_changed"]),
            *(str(c["added"].get(k, 0)) for k in CLASSES), many(c["relabelled"]),
            many(c["removed"]), str(c["rejected"])]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=ROOT.parent / "shared/data/partscounter")
    ap.add_argument("--out", type=Path, default=ROOT / "experiments/results/audit.md")
    args = ap.parse_args()
    if not (args.root / "data.yaml").is_file():
        sys.exit(f"audit: {args.root} is not the partscounter dataset (no data.yaml)")
    got = {name: changes(args.root, read_audit(ROOT / "data/audits" / f))
           for name, f in AUDITS.items()}
    rows = [f"| {name} | " + " | ".join(cells(c)) + " |" for name, c in got.items()]
    first, second = got.values()
    beyond = [str(second["added"].get(k, 0) - first["added"].get(k, 0)) for k in CLASSES]
    rows.append("| the second look beyond the first | — | "
                f"{second['frames_changed'] - first['frames_changed']} | " + " | ".join(beyond)
                + f" | — | — | {second['rejected'] - first['rejected']} |")
    for r in rows:
        print(r)
    write(args.out, table(
        "`.venv/bin/python benchmarks/audit.py` (each audit against the label files as shipped, "
        "as `pickplace.data.bake` counts it):",
        ["audit", "frames audited", "frames changed", "CAP added", "RES added", "OTHER added",
         "relabelled", "removed", "junk regions"], rows))


if __name__ == "__main__":
    main()
