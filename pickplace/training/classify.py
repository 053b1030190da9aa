"""`task=classify`: the paper's recipe, k-fold CV over the crops and then a final model on all of
them, and what its run folder gets, as `training/detect.py` is heatnet's.

The net is built by `kfold.make_model` (`models.build`, the one place a network is made), trained
by `kfold.run_grid` (a `-m` sweep of hidden sizes and preprocessings at once: `sweep.py`), saved in
`checkpoint.py`'s one format (`report.save_checkpoint`) and exported by `export.py`.
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig

from pickplace.atomic import write_file
from pickplace.training import checkpoint, report
from pickplace.training.data import load_train_data
from pickplace.training.kfold import run_grid
from pickplace.training.sweep import batched_results, sweep_grid


def run_task(cfg: DictConfig, run_dir: Path, done: bool) -> float:
    """The train entry point's task=classify: skip a finished run (`done`), else cross-validate,
    train the final model, write the run folder and say what it reached. Returns the mean CV
    accuracy (what a sweeper such as Optuna maximises)."""
    if done:
        m = json.loads((run_dir / "metrics.json").read_text())
        print(
            f"train: {run_dir} already finished (cv {100 * m['cv_accuracy_mean']:.2f} %), skipped"
        )
        return m["cv_accuracy_mean"]
    grid = sweep_grid(cfg)
    pre = str(cfg.preprocess.method)
    if grid is None:
        data = {pre: load_train_data(cfg)}
        results = run_grid(cfg, data, [int(cfg.hidden)])
    else:
        pres, hiddens = grid
        data = {p: load_train_data(cfg, p) for p in pres}
        results = batched_results(cfg, [pres, hiddens], lambda: run_grid(cfg, data, hiddens))
    res = results[(pre, int(cfg.hidden))]
    d = data[pre]
    m = report.metrics(cfg, res, d)
    report.tensorboard(run_dir, cfg, res, d, m)
    for name, held in d.holdout_files().items():  # frames never trained on, for `only=`
        write_file(run_dir / name, "".join(n + "\n" for n in held).encode())
    write_file(run_dir / "cv_outputs.jsonl", report.cv_outputs(res, d))
    if cfg.final_model:
        report.save_checkpoint(checkpoint.path_of(run_dir), cfg, res, d, m)
    report.write_metrics(run_dir / "metrics.json", m)  # last: its presence means "finished"
    folds = " ".join(f"{100 * a:.2f}" for a in res.fold_acc)
    batched = f", batched with {res.batched_with} configs" if res.batched_with > 1 else ""
    print(
        f"train: {cfg.data.name} {cfg.model.name}/{cfg.optim.name} {pre} hidden={cfg.hidden}: "
        f"cv accuracy {100 * res.mean:.2f} % (± {100 * res.std:.2f}; folds {folds}) "
        f"in {res.seconds:.1f} s{batched}{report.stall_note(m['stalled'])} -> {run_dir}"
    )
    return res.mean
