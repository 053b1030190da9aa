"""The Table 1 sweep's training time: our batched GD against a per-model PyTorch loop and sklearn.

    .venv/bin/python benchmarks/train.py [--iters 20000] [--full]

The workload is the paper's: 10 configurations (hidden 25, 30, 40, 50, 70 x Model 1 resize /
Model 2 center) x 5 folds, full-batch gradient descent at rate 0.1, lambda 1, on the default
synthetic training crops. Ours trains all 50 models as one program. The baselines train one model
at a time: an eager PyTorch loop (autograd + SGD, the same arithmetic) and scikit-learn's
MLPClassifier (logistic units, full-batch SGD, no momentum); by default each times one model per
hidden size (fold 0, Model 1) and scales by the 10 (preprocess, fold) pairs (`--full`: all 50).
It checks that the eager loop reaches the same fold accuracies as ours and prints sklearn's.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import torch

from pickplace.data.crops import CropSpec, load
from pickplace.data.folds import kfold
from pickplace.data.sources import resolve_root
from pickplace.training.batched_gd import Job, ex4_init, train_gd
from pickplace.training.kfold import job_seed
from pickplace.training.reference import gd_one

HIDDEN = (25, 30, 40, 50, 70)
PRE = ("resize", "center")


def crops() -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
    root = resolve_root("data/synthetic", "synthetic")
    out = {}
    for p in PRE:
        cs = load(CropSpec(str(root), "train", preprocess=p), "data/cache")
        out[p] = (torch.from_numpy(cs.x).flatten(1), torch.from_numpy(cs.y))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=20000)
    ap.add_argument("--full", action="store_true", help="time all 50 models in each baseline")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    data = crops()
    y = data["resize"][1].numpy()
    folds = kfold(y, 5, seed=0)
    everything = np.arange(len(y))
    jobs, keys = [], []
    for d, p in enumerate(PRE):
        for h in HIDDEN:
            for f, held in enumerate(folds):
                jobs.append(Job(d, np.setdiff1d(everything, held), h, job_seed(0, f, h), held))
                keys.append((p, h, f))
    xs = [data[p][0] for p in PRE]
    ys = [data[p][1] for p in PRE]
    print(f"workload: {len(jobs)} models ({len(HIDDEN)} hidden x {len(PRE)} preprocessings x "
          f"5 folds), {len(y)} crops, {args.iters} full-batch GD steps each, "
          f"{args.threads} threads")

    t0 = time.perf_counter()
    res = train_gd(xs, ys, jobs, 2, lam=1.0, lr=0.1, iters=args.iters, log_every=100)
    ours = time.perf_counter() - t0
    acc = {}
    for key, r in zip(keys, res, strict=True):
        acc[key] = r.history[-1]["val_acc"]

    # The timed baseline models: fold 0 of Model 1 at each hidden size, so that the cost of one
    # model per hidden size, times the 10 (preprocess, fold) pairs, is the sweep's cost.
    if args.full:
        pick = list(range(len(jobs)))
    else:
        pick = [keys.index(("resize", h, 0)) for h in HIDDEN]
    n_base = len(pick)
    t_eager, t_sk, agree, rows = 0.0, 0.0, [], []
    for i in pick:
        job, key = jobs[i], keys[i]
        x, yy = xs[job.data], ys[job.data]
        t1, t2 = ex4_init(job, x.shape[1], 2, torch.float32)
        t0 = time.perf_counter()
        net = gd_one(x[job.train], yy[job.train], t1, t2, 1.0, 0.1, args.iters)
        t_eager += time.perf_counter() - t0
        with torch.no_grad():
            eager_acc = float((net(x[job.val]).argmax(1) == yy[job.val]).double().mean())
        agree.append(abs(eager_acc - acc[key]) < 1e-6)  # float32 ratio vs float64 ratio
        from sklearn.neural_network import MLPClassifier

        sk = MLPClassifier(hidden_layer_sizes=(job.hidden,), activation="logistic", solver="sgd",
                           learning_rate_init=0.1, momentum=0.0, batch_size=len(job.train),
                           alpha=1.0 / len(job.train), max_iter=args.iters, tol=0.0,
                           n_iter_no_change=args.iters + 1, shuffle=False, random_state=job.seed)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sk.fit(x[job.train].numpy(), yy[job.train].numpy())
        t_sk += time.perf_counter() - t0
        sk_acc = float(np.mean(sk.predict(x[job.val].numpy()) == yy[job.val].numpy()))
        rows.append((key, acc[key], eager_acc, sk_acc))
    scale = len(jobs) / n_base
    print("\n  fold accuracy of the timed baseline models (ours | eager loop | sklearn):")
    for (p, h, f), a, e, s in rows:
        print(f"    {p:6s} h{h:<3d} fold {f}: {100 * a:6.2f} | {100 * e:6.2f} | {100 * s:6.2f}")
    print(f"\n  eager loop reaches the same accuracy as ours: {all(agree)} "
          f"({sum(agree)}/{len(agree)})")
    mean = {p: np.mean([a for (pp, _, _), a in acc.items() if pp == p]) for p in PRE}
    print(f"  our mean CV accuracy: resize {100 * mean['resize']:.2f} %, center "
          f"{100 * mean['center']:.2f} %")
    what = "measured" if args.full else f"{n_base} models timed, scaled x{scale:.0f}"
    print(f"\n  {'ours: batched GD, 50 models at once':44s} {ours:8.1f} s   1.00x")
    te, ts = t_eager * scale, t_sk * scale
    for name, t in (("per-model eager PyTorch loop", te), ("sklearn MLPClassifier", ts)):
        print(f"  {name + ' (' + what + ')':44s} {t:8.1f} s  {t / ours:5.1f}x slower")
    print("  target: the whole sweep in <= 60 s on this 2-core machine")


if __name__ == "__main__":
    main()
