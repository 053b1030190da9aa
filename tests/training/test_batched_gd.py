"""The batched GD (every layout and step) equals the plain per-model loop."""

import numpy as np
import pytest
import torch

from pickplace.training.batched_gd import Job, ex4_init, train_gd
from pickplace.training.reference import gd_one


def _data(n=40, d=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.rand(n, d, generator=g, dtype=torch.float64)
    y = (x[:, :4].sum(1) > 2).long()
    return x, y


LAYOUTS = [(lay, st) for lay in ("fold", "shared") for st in ("gram", "direct")]


@pytest.fixture(scope="module")
def five_jobs():
    """Two datasets, five jobs (folds of different rows, hidden sizes, seeds), and each job's
    model from the plain per-model loop: the reference every layout is held to, trained once."""
    x1, y1 = _data(seed=0)
    x2, y2 = _data(seed=1)
    rng = np.random.default_rng(0)
    perm = rng.permutation(40)
    folds = [np.sort(perm[:30]), np.sort(perm[10:])]  # two folds of different rows
    jobs = [
        Job(data=d, train=f, hidden=h, seed=s)
        for s, (d, f, h) in enumerate(
            [
                (0, folds[0], 3),
                (0, folds[0], 5),
                (0, folds[1], 4),
                (1, folds[0], 5),
                (1, np.sort(perm[:25]), 2),
            ]
        )
    ]
    refs = []
    for job in jobs:
        xs, ys = (x1, y1) if job.data == 0 else (x2, y2)
        t1, t2 = ex4_init(job, 16, 2)
        refs.append(gd_one(xs[job.train], ys[job.train], t1, t2, lam=0.7, lr=0.5, iters=300))
    return [x1, x2], [y1, y2], jobs, refs


@pytest.mark.parametrize("layout,step", LAYOUTS + [("auto", "auto")])
def test_batched_equals_per_model_loop_float64(five_jobs, layout, step):
    xs, ys, jobs, refs = five_jobs
    res = train_gd(
        xs, ys, jobs, n_out=2, lam=0.7, lr=0.5, iters=300, dtype=torch.float64,
        layout=layout, step=step,
    )
    for job, r, ref in zip(jobs, res, refs, strict=True):
        t1, _ = ex4_init(job, 16, 2)
        assert torch.allclose(r.theta1, ref.theta1.detach(), atol=1e-10, rtol=0)
        assert torch.allclose(r.theta2, ref.theta2.detach(), atol=1e-10, rtol=0)
        assert not torch.allclose(r.theta1, t1)  # it did train


@pytest.mark.parametrize("layout,step", LAYOUTS)
def test_batched_with_unknown_targets_equals_per_model_loop(layout, step):
    """Partial labels: rows that are no class (0, 0) and (row, class) targets unknown (NaN)
    train the same in the batched program as in the per-model autograd loop."""
    x, y = _data(n=40)
    t = torch.nn.functional.one_hot(y, 2).double()
    t[::5] = 0.0  # junk: known to be neither class
    t[1::7, 1] = float("nan")  # a frame that does not label class 1
    t[2::9, 0] = float("nan")
    rng = np.random.default_rng(1)
    perm = rng.permutation(40)
    jobs = [Job(0, np.sort(perm[:30]), 4, seed=1, val=np.sort(perm[30:])),
            Job(0, np.sort(perm[8:]), 3, seed=2, val=np.sort(perm[:8]))]
    res = train_gd([x], [t], jobs, n_out=2, lam=0.7, lr=0.5, iters=200, log_every=100,
                   dtype=torch.float64, layout=layout, step=step)
    for job, r in zip(jobs, res, strict=True):
        t1, t2 = ex4_init(job, 16, 2)
        ref = gd_one(x[job.train], t[job.train], t1, t2, lam=0.7, lr=0.5, iters=200)
        assert torch.allclose(r.theta1, ref.theta1.detach(), atol=1e-10, rtol=0)
        assert torch.allclose(r.theta2, ref.theta2.detach(), atol=1e-10, rtol=0)
        from pickplace.models.cost import paper_cost

        loss = paper_cost(ref(x[job.train]), t[job.train], ref.non_bias_weights(), 0.7).item()
        assert abs(r.history[-1]["loss"] - loss) < 1e-10
    # A full-mask job is the index-label job exactly.
    full = train_gd([x], [torch.nn.functional.one_hot(y, 2).double()], jobs[:1], 2, 0.7, 0.5, 50,
                    dtype=torch.float64, layout=layout, step=step)[0]
    idx = train_gd([x], [y], jobs[:1], 2, 0.7, 0.5, 50, dtype=torch.float64, layout=layout,
                   step=step)[0]
    assert torch.equal(full.theta1, idx.theta1) and torch.equal(full.theta2, idx.theta2)


@pytest.mark.parametrize("layout,step", LAYOUTS)
def test_logged_loss_and_val_accuracy_match_direct_computation(layout, step):
    from pickplace.models.cost import paper_cost
    from pickplace.models.mlp import MLP

    x, y = _data(n=50)
    tr, va = np.arange(40), np.arange(40, 50)
    job = Job(data=0, train=tr, hidden=6, seed=3, val=va)
    other = Job(data=0, train=np.arange(10, 50), hidden=3, seed=4, val=np.arange(10))
    res = train_gd(
        [x], [y], [job, other], n_out=2, lam=1.0, lr=1.0, iters=200, log_every=50,
        dtype=torch.float64, layout=layout, step=step,
    )[0]
    assert [h["step"] for h in res.history] == [0, 50, 100, 150, 200]
    net = MLP(16, 6, 2).double()
    with torch.no_grad():
        net.theta1.copy_(res.theta1)
        net.theta2.copy_(res.theta2)
    final = res.history[-1]
    loss = paper_cost(net(x[tr]), y[tr], net.non_bias_weights(), 1.0).item()
    assert abs(final["loss"] - loss) < 1e-10
    assert final["val_acc"] == (net(x[va]).argmax(1) == y[va]).double().mean().item()
    assert res.history[0]["loss"] > final["loss"]


def test_plan_picks_the_cheaper_layout_and_step():
    """Narrow models over many rows share one wide product; wide ones over few rows keep folds."""
    from pickplace.training.batched_gd import plan

    n = 1200
    folds = np.array_split(np.arange(n), 5)
    narrow = [Job(0, np.setdiff1d(np.arange(n), f), 25, val=f) for f in folds]
    narrow.append(Job(0, np.arange(n), 25))
    (bins,) = [plan(narrow, 400)]
    assert len(bins) == 1 and len(bins[0][0]) == 1 and not bins[0][1]  # one shared block, direct
    small = np.array_split(np.arange(300), 5)
    wide = [Job(0, np.setdiff1d(np.arange(300), f), h, val=f) for f in small for h in (25, 70, 120)]
    bins = plan(wide, 400)
    assert sum(len(b) for b, _ in bins) == 5 and all(g for _, g in bins)  # per fold, Gram
