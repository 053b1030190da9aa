"""`hparams_search=mlp` (configs/hparams_search/): the Optuna sweeper runs trials of train, each
scored by the value train returns (the CV accuracy), and writes the best one."""

from __future__ import annotations

import json

import yaml

from pickplace.data.synth import SynthConfig, build, write
from tests.conftest import compose_cfg, run_module


def test_two_trials_search_and_the_best_is_the_best_trial(tmp_path):
    cfg = SynthConfig(n_train=40, n_train_other=0, n_scenes=0)
    root = write(cfg, build(cfg), tmp_path / "ds")
    sweep = tmp_path / "sweep"
    r = run_module("pickplace.train", "hparams_search=mlp", "hydra.sweeper.n_trials=2",
                   f"data.root={root}", "data.negatives=false", "optim.iters=200",
                   "optim.passes=1", "folds=2", "progress=false", f"cache_dir={tmp_path}/cache",
                   f"hydra.sweep.dir={sweep}")
    assert r.returncode == 0, r.stderr
    trials = [json.loads(p.read_text()) for p in sweep.glob("*/metrics.json")]
    assert len(trials) == 2
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    top = max(trials, key=lambda m: m["cv_accuracy_mean"])
    assert best["best_value"] == top["cv_accuracy_mean"] > 0.5
    c = top["config"]
    assert best["best_params"]["hidden"] == c["hidden"] and best["best_params"]["lam"] == c["lam"]
    assert best["best_params"]["preprocess"] == c["preprocess"]["method"]
    for m in trials:  # inside the search space, each trial on its own (no batched grid)
        assert 5 <= m["config"]["hidden"] <= 60 and 0.01 <= m["config"]["lam"] <= 10.0
        assert m["config"]["batch_sweep"] is False
    assert not list(sweep.glob("*/model.pt"))  # final_model=false: a trial is its CV folds


def test_the_heatnet_search_maximises_the_held_out_found_share():
    cfg = compose_cfg("train", ["hparams_search=heatnet"])  # task=detect implied
    sweeper = cfg.hydra.sweeper
    assert sweeper.direction == "maximize" and str(cfg.hydra.mode) == "RunMode.MULTIRUN"
    assert set(sweeper.params) == {"optim.lr", "optim.weight_decay", "task.peak_spread"}
    assert cfg.optim.steps == 1000 and cfg.task.name == "detect"
