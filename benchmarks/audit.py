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

from omegaconf import OmegaConf
from results import ROOT, compose, table, write

from pickplace.data.audit import read_audit
from pickplace.data.bake import changes
from pickplace.data.exhaustive import rule_for

AUDITS = {"first pass (the default, `data=partscounter`)": "partscounter.audit.json",
          "first pass + the second look at the held-out runs (pass2)":
              "partscounter.pass2.audit.json"}


def cells(c: dict, classes: list[str]) -> list[str]:
    """A row's cells: frames audited and changed, boxes added per class, relabelled, removed,
    junk regions."""
    def many(d: dict) -> str:
        return ", ".join(f"{k} {v}" for k, v in d.items() if v) or "—"

    return [str(c["frames_audited"]), str(c["frames_changed"]),
            *(str(c["added"].get(k, 0)) for k in classes), many(c["off"]),
            many(c["relabelled"]), many(c["removed"]), str(c["rejected"])]


def minus(b: dict, a: dict) -> dict:
    """`changes` b less a, count by count (what the second look added to the first pass)."""
    return {k: ({n: v.get(n, 0) - a[k].get(n, 0) for n in sorted({*v, *a[k]})}
                if isinstance(v, dict) else v - a[k]) for k, v in b.items()}


def off_frame(root: Path, audit: dict, rule: dict) -> dict:
    """Boxes added of a class on frames that label another (`data.exhaustive`'s rule: a `1_*`
    frame boxes every resistor, so a capacitor added there is one the model also found)."""
    out: dict = {}
    for key, fa in audit.items():
        labels = rule_for(Path(key).stem, rule) or ()
        for c, n in changes(root, {key: fa})["added"].items():
            if labels and c not in labels and c != "OTHER":
                out[c] = out.get(c, 0) + n
    return dict(sorted(out.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=ROOT.parent / "shared/data/partscounter")
    ap.add_argument("--out", type=Path, default=ROOT / "experiments/results/audit.md")
    args = ap.parse_args()
    if not (args.root / "data.yaml").is_file():
        sys.exit(f"audit: {args.root} is not the partscounter dataset (no data.yaml)")
    audits = {name: read_audit(ROOT / "data/audits" / f) for name, f in AUDITS.items()}
    rule = OmegaConf.to_container(compose("train", ["data=partscounter"]).data.exhaustive)
    got = {name: {**changes(args.root, a), "off": off_frame(args.root, a, rule)}
           for name, a in audits.items()}
    classes = sorted({k for c in got.values() for k in c["added"]})
    first, second = got.values()
    got["pass2 minus the first pass"] = minus(second, first)
    rows = [f"| {name} | " + " | ".join(cells(c, classes)) + " |" for name, c in got.items()]
    for r in rows:
        print(r)
    write(args.out, table(
        "`.venv/bin/python benchmarks/audit.py` (each audit against the label files as shipped, "
        "as `pickplace.data.bake` counts it):",
        ["audit", "frames audited", "frames changed", *(f"{k} added" for k in classes),
         "of those, on the other class's frames", "relabelled", "removed", "junk regions"],
        rows))


if __name__ == "__main__":
    main()
