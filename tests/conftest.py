"""Shared test helpers: compose the project's Hydra configs as an entry point would."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from pickplace.cli import CONFIG_DIR

ROOT = Path(__file__).resolve().parent.parent
PARTSCOUNTER = ROOT.parent / "shared" / "data" / "partscounter"


def compose_cfg(name: str, overrides: list[str] | None = None) -> DictConfig:
    """The config `python -m ...` would run with these overrides (Hydra's Compose API)."""
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(name, overrides=overrides or [], return_hydra_config=True)


def run_module(module: str, *args: str, cwd: Path | None = None, timeout: float = 300):
    """Run `python -m module args...` as a user would; returns the CompletedProcess."""
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd or ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_without_torch(module: str, *args: str, timeout: float = 180):
    """Run `python -m module args...` in a fresh interpreter that fails unless the command
    exits 0 without torch ever imported (the deployed path's promise); returns the
    CompletedProcess, whose stdout ends with NO_TORCH."""
    argv = [module.rsplit(".", 1)[-1], *args]
    code = (
        f"import sys, runpy; sys.argv = {argv!r}\n"
        f"try:\n    runpy.run_module({module!r}, run_name='__main__')\n"
        "except SystemExit as e:\n    assert not e.code, e.code\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\nprint('NO_TORCH')"
    )
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def tiny_export(root: Path, work: Path) -> Path:
    """A small MLP trained on `root`'s label boxes and exported: `work`/exp, for arm tests.
    Two classes only (no negatives): 300 steps are too few to learn a reject, and these tests
    are about the arm."""
    r = run_module("pickplace.train", f"data.root={root}", f"hydra.run.dir={work}/run",
                   f"cache_dir={work}/cache", "data.crops=labels", "data.negatives=false",
                   "optim.iters=300",
                   "optim.passes=1", "folds=2", "progress=false", "log_every=100")
    assert r.returncode == 0, r.stderr
    r = run_module("pickplace.export", f"run={work}/run", f"out={work}/exp")
    assert r.returncode == 0, r.stderr
    return work / "exp"


@pytest.fixture(scope="session")
def small_export(tmp_path_factory) -> Path:
    """A trained MLP export with its reject (OTHER photos in training), as `make demo` makes
    checkpoints/demo but small, and one scene of 8 parts and 2 distractors beside it
    (`exp/../ds/images/scenes/scene_000.jpg`): built once per session."""
    from pickplace.data.synth import SynthConfig, build, write

    base = tmp_path_factory.mktemp("small_export")
    cfg = SynthConfig(n_train=60, n_train_other=30, n_scenes=1, n_scene_objects=8,
                      touch_share=0.0, distractors_per_scene=2)
    root = write(cfg, build(cfg), base / "ds")
    r = run_module("pickplace.train", f"data.root={root}", f"hydra.run.dir={base}/run",
                   f"cache_dir={base}/cache", "hidden=12", "optim.iters=800", "optim.passes=1",
                   "folds=2", "progress=false", "log_every=200")
    assert r.returncode == 0, r.stderr
    r = run_module("pickplace.export", f"run={base}/run", f"out={base}/exp")
    assert r.returncode == 0, r.stderr
    return base / "exp"


def _train_config(overrides: list[str]) -> dict:
    cfg = compose_cfg("train", overrides)
    return OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]),
                                  resolve=True)


def untrained_exports(base: Path) -> dict[str, Path]:
    """{"mlp": a classify export, "heatnet": a task=detect export} in `base`, both real (written
    by the export code) but untrained: for tests of what an export reads, not of its aim."""
    import torch

    from pickplace.models import MLP
    from pickplace.models.heatnet import HeatNet
    from pickplace.training.export import export, export_checkpoint

    torch.manual_seed(0)
    cfg = _train_config([])
    size, classes = int(cfg["preprocess"]["size"]), list(cfg["data"]["classes"])
    ck = {"model": "mlp", "state_dict": MLP(size * size, 5, len(classes)).state_dict(),
          "hidden": 5, "input_size": size, "preprocess": dict(cfg["preprocess"]),
          "classes": classes, "thresholds": {c: 0.5 for c in classes}, "config": cfg,
          "metrics": {"cv_accuracy_mean": 0.5}}
    (base / "run").mkdir(parents=True)
    torch.save(ck, base / "run" / "model.pt")
    mlp = export(base / "run", base / "mlp")
    dcfg = _train_config(["task=detect", "model.channels=[4,8,8,8]", "model.blocks=0",
                          "model.other=false"])  # the two channels of this state_dict
    dk = {"state_dict": HeatNet(2, (4, 8, 8, 8), 0).state_dict(), "classes": ["CAP", "RES"],
          "config": dcfg, "px_per_cm": 20.0, "thresholds": {"CAP": 0.3, "RES": 0.3},
          "metrics": {"steps": 0, "held_out": None, "train_seconds": 0.0}}
    heat = export_checkpoint({**dk, "task": "detect"}, base / "run", base / "heatnet")
    return {"mlp": mlp, "heatnet": heat}


@pytest.fixture
def compose_config():
    return compose_cfg
