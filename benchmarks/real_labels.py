"""`make real`'s four cells: the CNN trained on partscounter's labels as shipped or audited, scored
on either, on the same held-out capture runs.

    .venv/bin/python benchmarks/real_labels.py [--out experiments/results/real_labels.md]

Reads what `make real` (trained on the audit, `experiments/real/`) and `make real
REAL_LABELS=shipped` (`experiments/real_shipped/`) left: each run's evaluate of its pipeline
predictions with and without `audit=` (`holdout_eval`, `holdout_eval_audited`) and of its label-box
predictions; then what each training had (its run folder's metrics.json: the crops by kind, and
the reject thresholds its CV outputs gave). A run not made yet is a row that says so. Prints the
tables; `--out` also writes them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

sys.path.insert(0, str(ROOT / "benchmarks"))

from results import pct, write  # noqa: E402

RUNS = {"shipped": ROOT / "experiments" / "real_shipped", "audited": ROOT / "experiments" / "real"}
SCORED = {"shipped": "holdout_eval", "audited": "holdout_eval_audited"}
LABELS = {"shipped": "holdout_labels_eval", "audited": "holdout_labels_eval_audited"}
TRAINED = {"shipped": ROOT / "experiments" / "runs" / "partscounter_holdout_shipped",
           "audited": ROOT / "experiments" / "runs" / "partscounter_holdout"}  # REAL_RUN


def row(trained: str, scored: str) -> str:
    p = RUNS[trained] / SCORED[scored] / "metrics.json"
    if not p.is_file():
        return f"| {trained} | {scored} | not run ({p.relative_to(ROOT)} absent) ||||||||||"
    m = json.loads(p.read_text())
    c, r, s = m["per_class"]["CAP"], m["per_class"]["RES"], m["sorting"]
    lab = RUNS[trained] / LABELS[scored] / "metrics.json"
    on_labels = json.loads(lab.read_text())["whole_system_accuracy"] if lab.is_file() else None
    return (f"| {trained} | {scored} | {m['objects']} | {pct(m['fe_accuracy'])} | "
            f"{pct(m['whole_system_accuracy'])} | {pct(c['precision'])} / {pct(r['precision'])} | "
            f"{pct(c['recall'])} / {pct(r['recall'])} | {s['left_parts']} | {s['sorted_wrong']} | "
            f"{r['detections']} | {c['frames']} / {r['frames']} | {pct(on_labels)} |")


def training(trained: str) -> str:
    """The crops a training saw, by kind, and the thresholds its reject took from them."""
    p = TRAINED[trained] / "metrics.json"
    if not p.is_file():
        return f"| {trained} | not run ({p.relative_to(ROOT)} absent) ||||||"
    m = json.loads(p.read_text())
    c, rej = m["crop_stats"], m.get("reject") or {}
    thr = ", ".join(f"{k} {v:.3f}" for k, v in (rej.get("thresholds") or {}).items()) or "none"
    target = f" (at {100 * rej['precision_target']:g} % precision)" if rej else ""
    return (f"| {trained} | {c['objects']} | {c['other_boxes']} | {c['negatives']} | "
            f"{c['holdout_images']} ({c['holdout_crops']}) | {m['n_crops']} | {thr}{target} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    md = ["| trained on | scored on | objects | found % | whole system % | CAP / RES precision % "
          "| CAP / RES recall % | parts left on the table | picks in a wrong bin "
          "| RES picks on RES frames | CAP / RES frames | whole system on the label boxes % |",
          "|---|---|---:|---:|---:|---|---|---:|---:|---:|---|---:|"]
    md += [row(t, s) for t in ("shipped", "audited") for s in ("shipped", "audited")]
    md += ["", "What each training had, from its metrics.json: label boxes, OTHER boxes and blobs "
           "on no box over every frame read (`crop_stats`; a label box gives a crop of the box "
           "and, when one blob lies inside it, one of the blob), the held-out frames and their "
           "crops, and the crops its CV and final model trained on (the rest, less the excluded "
           "frames'):",
           "", "| trained on | label boxes | OTHER boxes | blobs on no box | frames held out "
           "(their crops) | crops trained on | reject thresholds |",
           "|---|---:|---:|---:|---:|---:|---|"]
    md += [training(t) for t in ("shipped", "audited")]
    text = "\n".join(md) + "\n"
    print(text, end="")
    if args.out:
        write(args.out, "*`.venv/bin/python benchmarks/real_labels.py --out "
              f"{args.out}`, after `make real` and `make real REAL_LABELS=shipped`*\n\n" + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
