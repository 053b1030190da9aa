"""Training time: the README's commands as a user runs them, and our batched GD against baselines.

    .venv/bin/python benchmarks/train.py [--iters 20000] [--skip-commands] [--both]
        [--out experiments/results/train_speed.md]

1. The commands, run exactly as the docs print them (fresh output folders, wall clock):
   the Table 1 sweep `python -m pickplace.train -m +experiment=table1` (10 configurations x 5
   folds + the 10 final models, 2 x 20000 GD steps, the paper's crops), and the paper's MLP on the
   real crops (5 folds + final, when ../shared/data/partscounter is there): its default
   `data=partscounter` (label boxes, their blobs and the reject's negatives) and the two-class
   label boxes alone. `--both` adds the same sweep on `data.crops=both`.
2. The same Table 1 work in-process for `--iters` steps: ours (all 60 models as one program)
   against one model at a time with an eager PyTorch loop (autograd, the same arithmetic) and
   scikit-learn's MLPClassifier (logistic units, full-batch SGD, no momentum). The baselines time
   one model per hidden size (fold 0, Model 1) and scale by the 12 (preprocess, fold or final)
   pairs; the eager loop must reach the same fold accuracies as ours.
3. The trainer's achieved float32 GFLOP/s (the products it computes, padding included) beside
   this machine's float32 matmul GFLOP/s on a 2048 x 2048 product (the limit it could reach).

It writes the three as one markdown file the docs include (benchmarks/results.py).
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from results import command, compose, table, write

from pickplace.training.batched_gd import Job, ex4_init, matmul_flops, train_gd
from pickplace.training.data import load_train_data
from pickplace.training.kfold import job_seed, make_folds
from pickplace.training.reference import gd_one

ROOT = Path(__file__).resolve().parent.parent
PC = ROOT.parent / "shared" / "data" / "partscounter"
HIDDEN = (25, 30, 40, 50, 70)
PRE = ("resize", "center")


def matmul_gflops(threads: int) -> float:
    """Median float32 GFLOP/s of a 2048^3 product: what this machine's cores can reach."""
    torch.set_num_threads(threads)
    a, b = torch.randn(2048, 2048), torch.randn(2048, 2048)
    a @ b
    ts = []
    for _ in range(7):
        t = time.perf_counter()
        a @ b
        ts.append(time.perf_counter() - t)
    return 2 * 2048**3 / statistics.median(ts) / 1e9


def run_command(args: list[str]) -> tuple[float, float | None, str]:
    """Wall seconds of `python -m pickplace.train args` in a fresh folder, the seconds its
    trainer reported (the batched training of every model, start-up and reports excluded), and
    what it trained (crops and CV, for a single run)."""
    with tempfile.TemporaryDirectory() as tmp:
        multi = "-m" in args
        where = f"hydra.sweep.dir={tmp}/sweep" if multi else f"hydra.run.dir={tmp}/run"
        t = time.perf_counter()
        stdout = command("train.py", "pickplace.train", *args, where, "progress=false")
        wall = time.perf_counter() - t
        trained = re.search(r"^train: .* in ([0-9.]+) s", stdout, re.M)
        what = "60 models x 40000 steps"
        if not multi:
            m = json.loads((Path(tmp) / "run" / "metrics.json").read_text())
            what = f"{m['n_crops']} crops, CV {100 * m['cv_accuracy_mean']:.2f} %"
        return wall, float(trained.group(1)) if trained else None, what


def table1_work(iters: int):
    """The sweep's jobs (10 configurations x (5 folds + final)) on the sweep's own crops."""
    cfg = compose("train", ["+experiment=table1"])
    datas = [load_train_data(cfg, p) for p in PRE]
    folds = make_folds(cfg, datas[0])
    n = len(datas[0].y)
    jobs, keys = [], []
    for d in range(len(PRE)):
        for h in HIDDEN:
            for f, held in enumerate(folds):
                jobs.append(Job(d, np.setdiff1d(np.arange(n), held), h, job_seed(0, f, h), held))
                keys.append((PRE[d], h, f))
            jobs.append(Job(d, np.arange(n), h, job_seed(0, len(folds), h)))
            keys.append((PRE[d], h, "final"))
    xs = [dd.x.flatten(1) for dd in datas]
    ys = [dd.y for dd in datas]
    return xs, ys, jobs, keys


def baselines(xs, ys, jobs, keys, acc, iters: int) -> tuple[float, float, list, int]:
    """Eager loop and sklearn seconds for one model per hidden size, and their accuracies."""
    from sklearn.neural_network import MLPClassifier

    pick = [keys.index(("resize", h, 0)) for h in HIDDEN]
    t_eager, t_sk, rows = 0.0, 0.0, []
    for i in pick:
        job, key = jobs[i], keys[i]
        x, yy = xs[job.data], ys[job.data]
        t1, t2 = ex4_init(job, x.shape[1], 2, torch.float32)
        t0 = time.perf_counter()
        net = gd_one(x[job.train], yy[job.train], t1, t2, 1.0, 0.1, iters)
        t_eager += time.perf_counter() - t0
        with torch.no_grad():
            eager_acc = float((net(x[job.val]).argmax(1) == yy[job.val]).double().mean())
        sk = MLPClassifier(hidden_layer_sizes=(job.hidden,), activation="logistic", solver="sgd",
                           learning_rate_init=0.1, momentum=0.0, batch_size=len(job.train),
                           alpha=1.0 / len(job.train), max_iter=iters, tol=0.0,
                           n_iter_no_change=iters + 1, shuffle=False, random_state=job.seed)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sk.fit(x[job.train].numpy(), yy[job.train].numpy())
        t_sk += time.perf_counter() - t0
        sk_acc = float(np.mean(sk.predict(x[job.val].numpy()) == yy[job.val].numpy()))
        rows.append((key, acc[key], eager_acc, sk_acc))
    return t_eager, t_sk, rows, len(pick)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=20000, help="steps of the in-process comparison")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--skip-commands", action="store_true", help="only the in-process comparison")
    ap.add_argument("--both", action="store_true", help="also time the data.crops=both sweep")
    ap.add_argument("--out", type=Path, default=ROOT / "experiments" / "results" / "train_speed.md",
                    help="the markdown the docs include")
    args = ap.parse_args()
    md = []

    peak = {t: matmul_gflops(t) for t in (1, args.threads)}
    torch.set_num_threads(args.threads)
    print(f"this machine, float32 2048^3 matmul: {peak[1]:.0f} GFLOP/s on 1 thread, "
          f"{peak[args.threads]:.0f} on {args.threads}")

    if not args.skip_commands:
        print("\n1. the docs' commands (wall clock, fresh folders, start-up and data included)")
        cmds = [["-m", "+experiment=table1"]]
        if args.both:
            cmds.append(["-m", "+experiment=table1", "data.crops=both"])
        if PC.is_dir():
            cmds += [["data=partscounter"],
                     ["data=partscounter", "data.crops=labels", "data.negatives=false"]]
        rows = []
        for cmd in cmds:
            wall, train_s, what = run_command(cmd)
            inner = f" (training {train_s:.1f} s)" if train_s else ""
            print(f"  python -m pickplace.train {' '.join(cmd):60s} {wall:7.1f} s{inner}  {what}")
            rows.append(f"| `python -m pickplace.train {' '.join(cmd)}` | {what} | {wall:.1f} s | "
                        + (f"{train_s:.1f} s |" if train_s else "|"))
        md.append(table("One run of each command as printed, data already built (wall clock)",
                        ["command", "trains", "wall", "of it training"], rows))

    print(f"\n2. Table 1's 60 models in-process, {args.iters} GD steps each, "
          f"{args.threads} threads")
    xs, ys, jobs, keys = table1_work(args.iters)
    t0 = time.perf_counter()
    res = train_gd(xs, ys, jobs, 2, lam=1.0, lr=0.1, iters=args.iters, log_every=100)
    ours = time.perf_counter() - t0
    acc = {k: r.history[-1].get("val_acc") for k, r in zip(keys, res, strict=True)}
    t_eager, t_sk, rows, n_timed = baselines(xs, ys, jobs, keys, acc, args.iters)
    scale = len(jobs) / n_timed
    print("  fold accuracy of the timed baseline models (ours | eager loop | sklearn):")
    for (p, h, f), a, e, s in rows:
        print(f"    {p:6s} h{h:<3d} fold {f}: {100 * a:6.2f} | {100 * e:6.2f} | {100 * s:6.2f}")
    same = sum(abs(e - a) < 1e-6 for _, a, e, _ in rows)
    print(f"  eager loop reaches the same accuracy as ours: {same}/{len(rows)}")
    print(f"  {'ours: batched GD, 60 models at once':50s} {ours:8.1f} s   1.00x")
    what = f"{n_timed} models timed, scaled x{scale:.0f}"
    trows = [f"| ours: batched GD, 60 models at once | {ours:.1f} s | 1.0x |"]
    for name, t in (("per-model eager PyTorch loop", t_eager), ("sklearn MLPClassifier", t_sk)):
        print(f"  {name + ' (' + what + ')':50s} {t * scale:8.1f} s  {t * scale / ours:5.1f}x")
        extra = f"; same fold accuracies: {same}/{len(rows)}" if "eager" in name else ""
        trows.append(f"| {name} ({what}{extra}) | {t * scale:.0f} s | {t * scale / ours:.1f}x |")

    flops = matmul_flops(jobs, xs[0].shape[1], 2) * args.iters
    achieved = (f"achieved: {flops / ours / 1e9:.0f} GFLOP/s in the trainer's products "
                f"({flops / 1e12:.2f} TFLOP in {ours:.1f} s) vs the {peak[args.threads]:.0f} "
                f"GFLOP/s a {args.threads}-thread 2048^3 matmul reaches here "
                f"({peak[1]:.0f} on one thread)")
    print(f"\n3. {achieved}")
    md.append(table(f"Table 1's 60 models x {args.iters} steps in-process, {args.threads} threads",
                    ["how", "time", "against ours"], trows,
                    f"\n{achieved[0].upper() + achieved[1:]}.\n"))
    flags = "".join(f" --{k.replace('_', '-')} {v}" for k, v in vars(args).items()
                    if k in ("iters", "threads") and v != ap.get_default(k))
    flags += "".join(f" --{k.replace('_', '-')}" for k in ("skip_commands", "both")
                     if vars(args)[k])
    write(args.out, f"*`.venv/bin/python benchmarks/train.py{flags}`:*\n\n" + "\n".join(md))


if __name__ == "__main__":
    main()
