"""`python -m pickplace.train model=mlp hidden=25`: k-fold CV, then a final model on all data.

The run folder (`hydra.run.dir=DIR` pins it) gets metrics.json, model.pt and TensorBoard events.
With `-m` it sweeps (Table 1: `-m +experiment=table1`, configs/experiment/table1.yaml); a sweep that
was killed can be rerun with the same `hydra.sweep.dir=` and skips the jobs that finished.
`task=classify` (the paper's) runs `training/classify.py`, `task=detect` (heatnet)
`training/detect.py`: each says how its model is built, trained and saved.
"""

from __future__ import annotations

from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.errors import require
from pickplace.schema.given import notes, say

require("train", "torch")  # the lean install: one line naming the extra, not a traceback
from pickplace.training import checkpoint  # noqa: E402


def run(cfg: DictConfig) -> float:
    say("train", notes("train", cfg))  # options task=detect ignores (hidden=10 ...)
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    done = checkpoint.finished(run_dir, cfg)
    if cfg.task.name == "detect":  # heatnet on whole frames, one process or several (torchrun)
        from pickplace.training.detect import run_task
    else:  # each task imports only its own (the classifier's trainers: ~0.6 s)
        from pickplace.training.classify import run_task
    return run_task(cfg, run_dir, done)


def main() -> None:
    hydra_main("train", run, "train")


if __name__ == "__main__":
    main()
