"""`python -m pickplace.train model=mlp hidden=25`: k-fold CV, then a final model on all data.

The run folder (`hydra.run.dir=DIR` pins it) gets metrics.json, model.pt and TensorBoard events.
With `-m` it sweeps (Table 1: `-m +experiment=table1`, configs/experiment/table1.yaml); a sweep that
was killed can be rerun with the same `hydra.sweep.dir=` and skips the jobs that finished.
"""

from __future__ import annotations

import json
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from pickplace.atomic import write_file
from pickplace.cli import hydra_main
from pickplace.errors import require
from pickplace.schema.given import notes, say

require("train", "torch")  # the lean install: one line naming the extra, not a traceback
from pickplace.training import checkpoint, report  # noqa: E402
from pickplace.training.data import load_train_data  # noqa: E402
from pickplace.training.kfold import run_grid  # noqa: E402
from pickplace.training.sweep import batched_results, sweep_grid  # noqa: E402


def _finished(run_dir: Path, cfg: DictConfig) -> bool:
    """A previous run of exactly this config completed here (its metrics.json is last written)."""
    p = run_dir / "metrics.json"
    if not p.is_file() or (cfg.final_model and not checkpoint.path_of(run_dir).is_file()):
        return False
    try:
        old = json.loads(p.read_text())["config"]
    except (ValueError, KeyError):
        return False
    new = OmegaConf.to_container(cfg, resolve=True)
    return {k: v for k, v in old.items() if k != "progress"} == {
        k: v for k, v in new.items() if k != "progress"
    }


def run(cfg: DictConfig) -> float:
    say("train", notes("train", cfg))  # options task=detect ignores (hidden=10 ...)
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    if cfg.task.name == "detect":  # heatnet on whole frames, one process or several (torchrun)
        from pickplace.training.detect import run_task

        return run_task(cfg, run_dir, _finished(run_dir, cfg))
    if _finished(run_dir, cfg):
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


def main() -> None:
    hydra_main("train", run, "train")


if __name__ == "__main__":
    main()
