"""`make real`'s four cells: the CNN trained on partscounter's labels as shipped or audited, scored
on either, on the same held-out capture runs (issue 21, item 8).

    .venv/bin/python benchmarks/real_labels.py [--out experiments/results/real_labels.md]

Reads what `make real` (trained on the audit, `experiments/real/`) and `make real
REAL_LABELS=shipped` (`experiments/real_shipped/`) left: each run's evaluate of its pipeline
predictions with and without `audit=` (`holdout_eval`, `holdout_eval_audited`) and of its label-box
predictions. A run not made yet is a row that says so. Prints the table; `--out` also writes it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pickplace.atomic import write_file  # noqa: E402

RUNS = {"shipped": ROOT / "experiments" / "real_shipped", "audited": ROOT / "experiments" / "real"}
SCORED = {"shipped": "holdout_eval", "audited": "holdout_eval_audited"}
LABELS = {"shipped": "holdout_labels_eval", "audited": "holdout_labels_eval_audited"}


def pct(v) -> str:
    return "—" if v is None else f"{100 * v:.1f}"


def row(trained: str, scored: str) -> str:
    p = RUNS[trained] / SCORED[scored] / "metrics.json"
    if not p.is_file():
        return f"| {trained} | {scored} | not run ({p.relative_to(ROOT)} absent) |||||||"
    m = json.loads(p.read_text())
    c, r, s = m["per_class"]["CAP"], m["per_class"]["RES"], m["sorting"]
    lab = RUNS[trained] / LABELS[scored] / "metrics.json"
    on_labels = json.loads(lab.read_text())["whole_system_accuracy"] if lab.is_file() else None
    return (f"| {trained} | {scored} | {m['objects']} | {pct(m['fe_accuracy'])} | "
            f"{pct(m['whole_system_accuracy'])} | {pct(c['precision'])} / {pct(r['precision'])} | "
            f"{pct(c['recall'])} / {pct(r['recall'])} | {s['left_parts']} | {pct(on_labels)} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    md = ["| trained on | scored on | objects | found % | whole system % | CAP / RES precision % "
          "| CAP / RES recall % | parts left on the table | whole system on the label boxes % |",
          "|---|---|---:|---:|---:|---|---|---:|---:|"]
    md += [row(t, s) for t in ("shipped", "audited") for s in ("shipped", "audited")]
    text = "\n".join(md) + "\n"
    print(text, end="")
    if args.out:
        write_file(args.out, text.encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
