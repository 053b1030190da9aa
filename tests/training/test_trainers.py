"""The one-model trainers: lbfgs converges, cg trains without torch's warning, and the stall rule
tells a fit that stopped moving near chance from one that converged or is still learning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch

from pickplace.data.synth import SynthConfig, build, write
from pickplace.models.cost import paper_cost
from pickplace.training import trainers
from pickplace.training.data import load_train_data
from pickplace.training.kfold import make_model
from tests.conftest import compose_cfg


@pytest.fixture(scope="module")
def crops(tmp_path_factory):
    """40 label-box crops of a tiny synthetic set (20 CAP, 20 RES), float64, and the config."""
    work = tmp_path_factory.mktemp("trainers")
    syn = SynthConfig(n_train=40, n_scenes=0, n_scene_objects=0, n_train_other=0)
    root = write(syn, build(syn), work / "ds")
    cfg = compose_cfg("train", [f"data.root={root}", f"cache_dir={work}/cache",
                                "data.crops=labels", "progress=false"])
    d = load_train_data(cfg)
    return cfg, d.x.double(), d.t.double(), d.y.numpy()


@pytest.mark.parametrize("seed", [0, 1])
def test_lbfgs_converges_where_it_used_to_freeze(crops, seed):
    # Before the line search had a budget (max_eval 1), every seed here froze by iteration 10 at
    # a loss of 1.28-1.40 and 50-72 % training accuracy, the stall rule's case.
    cfg, x, y, lab = crops
    model = make_model(cfg, 5, x[0].numel(), 2, seed).double()
    hist = trainers.fit_lbfgs(model, x, y, 1.0, iters=60, history=20, line_search=25)
    assert [r["step"] for r in hist] == list(range(0, 61, 10))
    assert hist[-1]["loss"] < 0.4 * hist[0]["loss"], hist
    assert hist[-1]["train_acc"] >= 0.95
    assert trainers.stalls({"fold0": hist}, trainers.chance(lab)) == []


def test_cg_trains_without_a_warning(crops):
    cfg, x, y, _ = crops
    model = make_model(cfg, 5, x[0].numel(), 2, 0).double()
    with torch.no_grad():
        start = float(paper_cost(model(x), y, model.non_bias_weights(), 1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # torch's "requires_grad=True to a scalar" was one
        hist = trainers.fit_cg(model, x, y, 1.0, iters=20)
    assert hist[-1]["loss"] < 0.5 * start and hist[-1]["train_acc"] >= 0.9


def test_chance_is_the_commonest_class_share():
    assert trainers.chance(np.array([0, 0, 0, 1, -1, -1])) == 0.75  # -1: no class, not counted
    assert trainers.chance(np.array([0, 1, 2, 2])) == 0.5
    assert trainers.chance(np.array([-1, -1])) == 0.0


def _hist(losses, accs, every=10):
    return [{"step": every * i, "loss": v, "train_acc": a}
            for i, (v, a) in enumerate(zip(losses, accs, strict=True))]


GOOD = _hist([1.4, 0.5, 0.3, 0.21, 0.2, 0.2, 0.2, 0.2], [0.5, 0.9, 0.97] + [0.99] * 5)


def test_a_fit_frozen_near_chance_is_stalled_from_the_first_flat_row():
    frozen = _hist([1.44, 1.33, 1.264, 1.264, 1.264, 1.264, 1.264, 1.264],
                   [0.50, 0.64, 0.52, 0.52, 0.52, 0.52, 0.52, 0.52])
    assert trainers.stalls({"fold0": GOOD, "fold1": frozen}, 0.5) == [
        {"fit": "fold1", "loss": 1.264, "step": 20, "train_acc": 0.52, "best_loss": 0.2}]
    # alone too (every fit of a run may freeze): near chance is enough
    assert [s["fit"] for s in trainers.stalls({"final": frozen}, 0.5)] == ["final"]
    # within 0.1 % of the last loss counts as flat
    wobble = _hist([1.4, 0.6930, 0.6931, 0.6935, 0.6932, 0.6931], [0.5] + [0.6] * 5)
    assert trainers.stalls({"fold0": wobble}, 0.5)[0]["step"] == 10


def test_a_fit_frozen_far_above_the_others_loss_is_stalled_though_above_chance():
    # issue 20's fold 1: frozen at 91 % training accuracy, its loss 1.14 where the others got 0.2
    high = _hist([1.42, 1.14, 1.14, 1.14, 1.14, 1.14], [0.5] + [0.91] * 5)
    assert [s["fit"] for s in trainers.stalls({"fold0": GOOD, "fold1": high}, 0.5)] == ["fold1"]
    # twice the best loss is still one of the crowd
    near = _hist([1.4, 0.4, 0.4, 0.4, 0.4, 0.4], [0.5] + [0.95] * 5)
    assert trainers.stalls({"fold0": GOOD, "fold1": near}, 0.5) == []


@pytest.mark.parametrize("losses, accs, why", [
    ([1.4, 0.3, 0.2, 0.2, 0.2, 0.2], [0.5, 0.9, 0.99, 0.99, 0.99, 0.99], "converged"),
    ([1.4, 1.3, 1.2, 1.1, 1.0, 0.9], [0.5, 0.5, 0.5, 0.52, 0.55, 0.6], "still learning"),
    ([1.264] * 6, [0.61] * 6, "above chance + 10 points, alone"),
    ([1.264] * 4, [0.5] * 4, "too short to tell"),
    ([1.264, 1.264, 1.264, 1.264, 1.264, 1.27], [0.5] * 6, "moved in the last row"),
])
def test_fits_that_are_not_stalled(losses, accs, why):
    assert trainers.stalls({"fold0": _hist(losses, accs)}, 0.5) == [], why


def test_chance_is_the_reference_not_a_half():
    # three classes 60/20/20: 65 % training accuracy is near "always the first class"
    flat = {"fold0": _hist([0.9] * 6, [0.65] * 6)}
    assert trainers.stalls(flat, 0.6) != []
    assert trainers.stalls(flat, 1 / 3) == []
