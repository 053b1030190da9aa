"""Hydra sweeps: one batched program for a whole Table 1 grid, and the aggregated table after it.

`python -m pickplace.train -m +experiment=table1` (or `-m hidden=25,30,40,50,70
preprocess=resize,center`) launches 10 jobs. The first job to start reads the sweep's grid from
`multirun.yaml` (Hydra writes it before any job runs: the sweeper's params, then the command
line), trains every (preprocess, hidden) of it in one batched tensor program and leaves the results
in the sweep folder; the other jobs, run in turn or in parallel, wait on a file lock and take
theirs from there. Each job still writes its own metrics.json, model.pt and TensorBoard events.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import io
import json
from pathlib import Path
from typing import Any

import torch
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from pickplace.atomic import write_file
from pickplace.paper import MODEL_NO, TABLE1, TABLE1_CHOICE, TABLE1_CHOICE_ACCURACY


def _sweep_values(overrides: list[str], key: str) -> list[str] | None:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    found = None
    for o in OverridesParser.create().parse_overrides(overrides):
        if o.get_key_element() == key:  # the last one wins, as in Hydra's basic sweeper
            found = (
                list(o.sweep_string_iterator())
                if o.is_sweep_override()
                else [o.get_value_element_as_str()]
            )
    return found


def sweep_grid(cfg: DictConfig) -> tuple[list[str], list[int]] | None:
    """(preprocesses, hidden sizes) of the running sweep, when this job can batch them."""
    if not cfg.batch_sweep or cfg.model.name != "mlp" or cfg.optim.name != "gd":
        return None
    try:
        hc = HydraConfig.get()
    except ValueError:
        return None
    if str(hc.mode) != "RunMode.MULTIRUN":
        return None
    path = Path(hc.sweep.dir) / "multirun.yaml"
    if not path.is_file():
        return None
    run = OmegaConf.load(path).hydra
    # The sweeper's params (an experiment config's grid) first, the command line after them.
    params = OmegaConf.select(run, "sweeper.params") or {}
    task = [f"{k}={v}" for k, v in params.items()] + list(run.overrides.task)
    try:
        hid = _sweep_values(task, "hidden") or [str(cfg.hidden)]
        pre = _sweep_values(task, "preprocess") or [str(cfg.preprocess.method)]
        hiddens = sorted({int(h) for h in hid})
    except Exception:  # a range or glob sweep we do not expand: train this job alone
        return None
    if int(cfg.hidden) not in hiddens or cfg.preprocess.method not in pre:
        return None
    return pre, hiddens


def batch_key(cfg: DictConfig, grid) -> str:
    """Jobs that differ only in hidden and preprocess share one batched result."""
    c = OmegaConf.to_container(cfg, resolve=True)
    c.pop("hidden", None)
    c.pop("preprocess", None)
    c.pop("progress", None)
    return hashlib.sha256(json.dumps([c, grid], sort_keys=True, default=str).encode()).hexdigest()[
        :16
    ]


def batched_results(cfg: DictConfig, grid, compute) -> dict:
    """The grid's results from the sweep folder's store, computing them under a lock if absent."""
    hc = HydraConfig.get()
    store = Path(hc.sweep.dir) / ".batched"
    store.mkdir(parents=True, exist_ok=True)
    key = batch_key(cfg, grid)
    path = store / f"{key}.pt"
    with open(store / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # parallel jobs wait here for the first one
        if path.is_file():
            return torch.load(path, weights_only=False)
        results = compute()
        write_file(path, lambda f: torch.save(results, f))
        return results


def best_by_paper_rule(rows: list[dict]) -> dict:
    """Highest accuracy; ties go to fewer hidden neurons (the paper's choice of 25 over 30)."""
    return max(rows, key=lambda r: (round(r["cv_accuracy_mean"], 10), -r["hidden"]))


def collect(sweep_dir: Path) -> list[dict]:
    """One row per finished classifier job of a sweep folder."""
    rows = []
    for p in sorted(Path(sweep_dir).glob("*/metrics.json")):
        m = json.loads(p.read_text())
        if "cv_accuracy_mean" not in m:  # a task=detect job: Table 1 is the classifier's
            continue
        c = m["config"]
        rows.append(
            {
                "job": p.parent.name,
                "data": c["data"]["name"],
                "model": c["model"]["name"],
                "optim": c["optim"]["name"],
                "preprocess": c["preprocess"]["method"],
                "hidden": int(c["hidden"]),
                "cv_accuracy_mean": m["cv_accuracy_mean"],
                "cv_accuracy_std": m["cv_accuracy_std"],
                "train_seconds": m["train_seconds"],
            }
        )
    return rows


def table(rows: list[dict]) -> tuple[str, str]:
    """(CSV, markdown) of a sweep, the paper's Table 1 numbers beside ours."""
    rows = sorted(rows, key=lambda r: (MODEL_NO.get(r["preprocess"], 9), r["hidden"], r["model"]))
    best = best_by_paper_rule(rows) if rows else None
    buf = io.StringIO()
    wr = csv.writer(buf)
    wr.writerow(
        [
            "data",
            "model_no",
            "preprocess",
            "classifier",
            "hidden",
            "cv_accuracy_percent",
            "cv_std_percent",
            "paper_accuracy_percent",
            "best",
        ]
    )
    md = [
        "| data | Model | preprocess | classifier | hidden | ours: CV accuracy % (± std) | "
        "paper % |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        paper = TABLE1.get((r["preprocess"], r["hidden"])) if r["model"] == "mlp" else None
        is_best = r is best
        acc, sd = 100 * r["cv_accuracy_mean"], 100 * r["cv_accuracy_std"]
        wr.writerow(
            [
                r["data"],
                MODEL_NO.get(r["preprocess"], ""),
                r["preprocess"],
                f"{r['model']}/{r['optim']}",
                r["hidden"],
                f"{acc:.5f}",
                f"{sd:.5f}",
                "" if paper is None else f"{paper:.5f}",
                int(is_best),
            ]
        )
        mark = " **best**" if is_best else ""
        md.append(
            f"| {r['data']} | {MODEL_NO.get(r['preprocess'], '')} | {r['preprocess']} | "
            f"{r['model']}/{r['optim']} | {r['hidden']} | {acc:.2f} (± {sd:.2f}){mark} | "
            f"{'' if paper is None else f'{paper:.2f}'} |"
        )
    if best:
        md.append("")
        md.append(
            f"Best by the paper's rule (highest accuracy, ties to fewer neurons): Model "
            f"{MODEL_NO.get(best['preprocess'], '?')} ({best['preprocess']}), "
            f"{best['hidden']} hidden, {100 * best['cv_accuracy_mean']:.2f} %. "
            f"The paper: Model {MODEL_NO[TABLE1_CHOICE[0]]}, {TABLE1_CHOICE[1]} hidden, "
            f"{TABLE1_CHOICE_ACCURACY:.2f} %."
        )
    return buf.getvalue(), "\n".join(md) + "\n"


def write_table(sweep_dir: Path) -> tuple[Path, Path] | None:
    rows = collect(sweep_dir)
    if not rows:
        return None
    c, m = table(rows)
    a = write_file(Path(sweep_dir) / "table1.csv", lambda f: f.write(c.encode()))
    b = write_file(Path(sweep_dir) / "table1.md", lambda f: f.write(m.encode()))
    return a, b


class TableCallback(Callback):
    """After a sweep, aggregate its jobs into table1.csv and table1.md in the sweep folder."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        out = write_table(Path(config.hydra.sweep.dir))
        if out:
            print(f"train: sweep table -> {out[1]}")
            print(out[1].read_text())
