"""Training choices on the synthetic default: what each `python -m pickplace.train` variant the
docs discuss gives in 5-fold CV, each run as a user runs it.

    .venv/bin/python benchmarks/train_choices.py [--cnn]
        [--out experiments/results/train_choices.md]

Each row is one command, in a fresh run folder, on data/synthetic (built by `make demo`): the
default (gradient descent on both crop kinds), L-BFGS, each crop kind alone, the faithful paper
extractor's blobs, Model 2's centred padding, and with `--cnn` the small CNN with Adam on the
blob crops under both preprocessings (a few minutes each on 2 cores). Per row: its CV accuracy
(mean ± std over the folds, what the summary line prints), the crops it trained on, its training
seconds, and its final model exported and run as `make demo` runs the demo's: the classifier on
the scenes' label boxes (`detector=labels`) and the whole system on the scenes (robust
extractor, reject included), both scored by `pickplace.evaluate`.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from results import ROOT, command, table, write

PROG = "train_choices.py"  # how its errors start
DATA = "data/synthetic"  # the default data.root: the scenes are its split "scenes"
MLP = [
    [],
    ["optim=lbfgs"],
    ["data.crops=extractor"],
    ["data.crops=labels"],
    ["data.crops=extractor", "extractor=paper"],
    ["data.crops=extractor", "preprocess=center"],
]
CNN = [
    ["model=cnn", "optim=adam", "data.crops=extractor"],
    ["model=cnn", "optim=adam", "data.crops=extractor", "preprocess=center"],
]


def measure(args: list[str]) -> tuple[dict, dict, dict]:
    """metrics.json of `python -m pickplace.train args` in a fresh run folder, and evaluate's
    metrics of its export on the scenes' label boxes and on the scenes."""
    with tempfile.TemporaryDirectory() as tmp:
        command(PROG, "pickplace.train", *args, f"hydra.run.dir={tmp}/run", "progress=false")
        command(PROG, "pickplace.export", f"run={tmp}/run", f"out={tmp}/exp")
        scored = []
        for name, extra in (("labels", ["detector=labels"]), ("scenes", [])):
            command(PROG, "pickplace.predict", f"weights={tmp}/exp", f"source={DATA}",
                    "split=scenes", *extra, f"out={tmp}/{name}.jsonl")
            command(PROG, "pickplace.evaluate", f"predictions={tmp}/{name}.jsonl",
                    f"source={DATA}", "split=scenes", f"out={tmp}/{name}_eval")
            scored.append(json.loads((Path(tmp) / f"{name}_eval" / "metrics.json").read_text()))
        return json.loads((Path(tmp) / "run" / "metrics.json").read_text()), *scored


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cnn", action="store_true", help="also the CNN rows (a few minutes each)")
    ap.add_argument("--out", type=Path,
                    default=ROOT / "experiments" / "results" / "train_choices.md")
    args = ap.parse_args()
    if not (ROOT / DATA / "meta").is_dir():
        sys.exit(f"{PROG}: no data/synthetic (run `make demo` first)")
    rows = []
    for extra in MLP + (CNN if args.cnn else []):
        m, labels, scenes = measure(extra)
        shown = " ".join(extra) or "(the default: gd, data.crops=both)"
        cv = f"{100 * m['cv_accuracy_mean']:.2f} % (± {100 * m['cv_accuracy_std']:.2f})"
        box = f"{100 * labels['classifier_accuracy']:.1f} %"
        whole = f"{100 * scenes['whole_system_accuracy']:.1f} %"
        print(f"  python -m pickplace.train {shown:55s} cv {cv}, {m['n_crops']} crops, "
              f"{m['train_seconds']:.0f} s; label boxes {box}, whole system {whole}", flush=True)
        name = f"`{' '.join(extra)}`" if extra else "(none: the default)"
        rows.append(f"| {name} | {cv} | {m['n_crops']} | {box} | {whole} | "
                    f"{m['train_seconds']:.0f} s |")
    flag = " --cnn" if args.cnn else ""
    header = ["overrides", "5-fold CV", "crops", "classifier on the scenes' label boxes",
              "whole system on the scenes", "training"]
    write(args.out, table(f"`.venv/bin/python benchmarks/train_choices.py{flag}` (each row "
                          "`python -m pickplace.train` with these overrides, on data/synthetic; "
                          "2 cores):", header, rows))


if __name__ == "__main__":
    main()
