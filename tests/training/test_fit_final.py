"""fit_final: a train run's final model without its folds, for benchmarks that test it elsewhere."""

import numpy as np
import pytest
import torch

from pickplace.data.synth import SynthConfig, build, write
from pickplace.training.data import load_train_data
from pickplace.training.kfold import fit_final, run_grid
from tests.conftest import compose_cfg


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = SynthConfig(n_train=40, n_scenes=0, n_scene_objects=0, n_train_other=0)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("fit_final") / "ds")


def _cfg_data(tiny, tmp_path, *overrides):
    cfg = compose_cfg("train", [f"data.root={tiny}", f"cache_dir={tmp_path}/cache",
                                "data.crops=labels", "folds=2", "progress=false",
                                "log_every=50", *overrides])
    return cfg, load_train_data(cfg)


@pytest.mark.parametrize("overrides", [
    ("model=mlp", "optim=gd", "optim.iters=150", "optim.passes=2", "hidden=6", "dtype=float64"),
    ("model=cnn", "optim=adam", "optim.epochs=3"),
], ids=["mlp_gd", "cnn_adam"])
def test_fit_final_is_the_train_runs_final_model(tiny, tmp_path, overrides):
    cfg, data = _cfg_data(tiny, tmp_path, *overrides)
    res = run_grid(cfg, {str(cfg.preprocess.method): data}, [int(cfg.hidden)])
    want = res[(str(cfg.preprocess.method), int(cfg.hidden))].final_state
    fin = fit_final(cfg, data)
    got = fin.model.state_dict()
    assert set(got) == set(want)
    for k, v in want.items():
        # run_grid keeps float32 copies; the weights agree to float32's rounding.
        assert torch.allclose(got[k].float(), v, rtol=1e-5, atol=1e-6), k
    assert [r["step"] for r in fin.history] == [r["step"] for r in res[
        (str(cfg.preprocess.method), int(cfg.hidden))].final_history]
    assert fin.seconds > 0 and not fin.model.training


def test_fit_final_lowers_the_cost_and_gives_one_output_per_class(tiny, tmp_path):
    cfg, data = _cfg_data(tiny, tmp_path, "optim.iters=300", "optim.passes=1", "hidden=5")
    fin = fit_final(cfg, data)
    assert fin.model.theta1.shape == (5, 401) and fin.model.theta2.shape == (2, 6)
    assert [r["step"] for r in fin.history] == list(range(0, 301, 50))
    assert fin.history[-1]["loss"] < 0.8 * fin.history[0]["loss"]
    with torch.no_grad():
        z = fin.model(data.x.to(next(fin.model.parameters()).dtype))
    assert z.shape == (len(data.y), 2)
    cls = data.y.numpy() >= 0
    assert np.mean(z.argmax(1).numpy()[cls] == data.y.numpy()[cls]) > 0.6
