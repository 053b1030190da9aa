"""The k-fold runner: every fold inside one job, per-fold and mean +- std accuracy, a final model.

With the paper's MLP and optimiser (`model=mlp optim=gd`) all folds, hidden sizes and
preprocessings asked for go through the batched trainer as one tensor program; any other model
or optimiser trains one model at a time. Initial weights depend only on (seed, fold, hidden), so a
batched sweep and single runs start every model from the same weights.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from omegaconf import DictConfig
from tqdm import tqdm

from pickplace.data.folds import kfold
from pickplace.errors import UserError
from pickplace.models import MLP, build
from pickplace.training import trainers
from pickplace.training.batched_gd import Job, train_gd
from pickplace.training.data import TrainData


@dataclass
class ConfigResult:
    """What one (preprocess, hidden) configuration gave."""

    preprocess: str
    hidden: int
    fold_acc: list[float]
    histories: list[list[dict]]  # per fold: rows {"step", "loss", "train_acc", "val_acc"}
    val_index: np.ndarray  # held-out rows of every fold, concatenated
    val_pred: np.ndarray  # their predicted classes (largest output)
    val_prob: np.ndarray  # (n, K) their outputs, sigmoid: what the reject thresholds come from
    final_state: dict | None = None  # model.state_dict() of the model trained on all the data
    final_history: list[dict] = field(default_factory=list)
    seconds: float = 0.0  # wall time of the training that produced this result (shared if batched)
    batched_with: int = 1  # configurations trained in the same batched program

    @classmethod
    def from_folds(cls, preprocess: str, hidden: int, folds: list[np.ndarray],
                   y_true: np.ndarray, probs: list[np.ndarray], histories: list[list[dict]],
                   **rest) -> ConfigResult:
        """Fold accuracies and the held-out rows, from each fold's outputs (folds' order).

        Accuracy is the paper's: over the crops that are one of the classes, the largest output
        right; the negatives (y = -1) are scored by the reject thresholds instead."""
        acc = []
        for held, p in zip(folds, probs, strict=True):
            cls_rows = y_true[held] >= 0
            acc.append(float(np.mean(p.argmax(1)[cls_rows] == y_true[held][cls_rows])))
        prob = np.concatenate(probs)
        return cls(preprocess, int(hidden), acc, histories, np.concatenate(folds),
                   prob.argmax(1), prob, **rest)

    @property
    def mean(self) -> float:
        return float(np.mean(self.fold_acc))

    @property
    def std(self) -> float:
        return float(np.std(self.fold_acc))


def job_seed(seed: int, fold: int, hidden: int) -> int:
    """Initial weights per (seed, fold, hidden); fold = k is the final model."""
    return int(seed) * 1_000_003 + int(fold) * 10_007 + int(hidden)


def device_of(cfg: DictConfig) -> torch.device:
    if cfg.device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise UserError("device=cuda: no GPU here; use device=auto or device=cpu")
    return torch.device(str(cfg.device))


def dtype_of(cfg: DictConfig) -> torch.dtype:
    if cfg.dtype not in ("float32", "float64"):
        raise UserError(f"dtype={cfg.dtype!r}: choose float32 or float64")
    return getattr(torch, cfg.dtype)


def make_folds(cfg: DictConfig, data: TrainData) -> list[np.ndarray]:
    # Every fold must hold crops of the classes to score: count the samples (or groups) with one.
    cls, k = (data.y >= 0).numpy(), int(cfg.folds)
    n_cls = int(cls.sum()) if data.groups is None else len(np.unique(data.groups[cls]))
    if n_cls < k:
        what = "samples" if data.groups is None else "groups (images or capture runs)"
        raise UserError(f"folds={k}: only {n_cls} {what} with crops of the classes "
                        f"{data.classes} (besides {int((~cls).sum())} negative crops)")
    try:
        return kfold(data.y.numpy(), int(cfg.folds), int(cfg.seed), data.groups)
    except ValueError as e:
        raise UserError(str(e)) from None


def classify_arch(cfg: DictConfig, hidden: int, n_in: int, n_out: int) -> dict:
    """The classifier's network (`models.build`) for this config: what model.pt records."""
    if cfg.model.name == "mlp":
        return {"name": "mlp", "n_in": n_in, "hidden": int(hidden), "n_out": n_out}
    if cfg.model.name == "cnn":
        return {"name": "cnn", "n_out": n_out, "channels": list(cfg.model.channels),
                "size": int(round(math.sqrt(n_in)))}
    raise UserError(f"model={cfg.model.name!r}: choose mlp or cnn")


def make_model(cfg: DictConfig, hidden: int, n_in: int, n_out: int, seed: int):
    arch = classify_arch(cfg, hidden, n_in, n_out)
    if arch["name"] == "mlp":
        return build(arch, init=str(cfg.model.init), generator=torch.Generator().manual_seed(seed))
    torch.manual_seed(seed)  # the CNN's layers draw from the global generator
    return build(arch)


def _check_finite(rows: list[dict], what: str) -> None:
    bad = [r for r in rows if not math.isfinite(r["loss"])]
    if bad:
        raise UserError(
            f"{what}: the loss became {bad[0]['loss']} at step {bad[0]['step']} "
            "(lower the learning rate or raise lam)"
        )


def _steps(cfg: DictConfig) -> int:
    o = cfg.optim
    return int(o.iters) * int(o.passes) if o.name in ("gd", "cg", "lbfgs") else int(o.epochs)


def run_grid(cfg: DictConfig, datas: dict[str, TrainData], hiddens: list[int]) -> dict:
    """Cross-validate every (preprocess, hidden); returns {(preprocess, hidden): ConfigResult}."""
    first = next(iter(datas.values()))
    for d in datas.values():
        if not torch.equal(d.y, first.y):
            raise UserError("the preprocessings gave different crops; cannot share folds")
    folds = make_folds(cfg, first)
    if cfg.model.name == "mlp" and cfg.optim.name == "gd":
        return _run_batched(cfg, datas, hiddens, folds)
    return _run_each(cfg, datas, hiddens, folds)


def _predict_mlp(theta1, theta2, x: torch.Tensor) -> np.ndarray:
    """(n, K) sigmoid outputs of one trained MLP."""
    net = MLP.of(theta1, theta2)
    with torch.no_grad():
        out = torch.sigmoid(net(x.flatten(1).to(theta1.device, theta1.dtype)))
    return out.double().cpu().numpy()


def _mlp_state(theta1, theta2) -> dict:
    return {"theta1": theta1.float().clone(), "theta2": theta2.float().clone()}


def _run_batched(cfg, datas, hiddens, folds) -> dict:
    n = len(next(iter(datas.values())).y)
    k = len(folds)
    pres = list(datas)
    jobs, keys = [], []
    everything = np.arange(n)
    for p_i, pre in enumerate(pres):
        for h in hiddens:
            for f, held in enumerate(folds):
                train = np.setdiff1d(everything, held)
                jobs.append(Job(p_i, train, int(h), job_seed(cfg.seed, f, h), held))
                keys.append((pre, h, f))
            if cfg.final_model:
                jobs.append(Job(p_i, everything, int(h), job_seed(cfg.seed, k, h)))
                keys.append((pre, h, "final"))
    xs = [datas[p].x.flatten(1) for p in pres]
    ys = [datas[p].t for p in pres]  # per-class targets, NaN where unknown
    steps = _steps(cfg)
    bar = tqdm(
        total=steps,
        desc=f"gd x{len(jobs)} models",
        disable=not cfg.progress,
        unit="step",
        leave=False,
    )
    last = [0]

    def on_log(t, rows):
        bar.update(t - last[0])
        last[0] = t
        losses = [r["loss"] for r in rows]
        if not all(math.isfinite(v) for v in losses):
            raise UserError(
                f"optim=gd: the loss became NaN/inf at step {t} (lower optim.lr or raise lam)"
            )
        bar.set_postfix(loss=f"{np.mean(losses):.4f}")

    t0 = time.perf_counter()
    res = train_gd(
        xs,
        ys,
        jobs,
        n_out=len(next(iter(datas.values())).classes),
        lam=float(cfg.lam),
        lr=float(cfg.optim.lr),
        iters=steps,
        log_every=int(cfg.log_every),
        dtype=dtype_of(cfg),
        device=device_of(cfg),
        on_log=on_log,
    )
    seconds = time.perf_counter() - t0
    bar.close()
    by_key = dict(zip(keys, res, strict=True))
    out = {}
    for p_i, pre in enumerate(pres):
        for h in hiddens:
            rs = [by_key[(pre, h, f)] for f in range(len(folds))]
            preds = [_predict_mlp(r.theta1, r.theta2, xs[p_i][held])
                     for r, held in zip(rs, folds, strict=True)]
            fin = by_key.get((pre, h, "final"))
            out[(pre, h)] = ConfigResult.from_folds(
                pre, h, folds, datas[pre].y.numpy(), preds, [r.history for r in rs],
                final_state=None if fin is None else _mlp_state(fin.theta1, fin.theta2),
                final_history=[] if fin is None else fin.history,
                seconds=seconds,
                batched_with=len(pres) * len(hiddens),
            )
    return out


@dataclass
class FinalModel:
    """A model trained on every crop of a dataset, no folds (`fit_final`)."""

    model: torch.nn.Module  # in eval mode, on device_of(cfg) in dtype_of(cfg); outputs are logits
    history: list[dict]  # rows {"step", "loss", "train_acc"}
    seconds: float  # wall time of the training alone


def fit_final(cfg: DictConfig, data: TrainData, hidden: int | None = None) -> FinalModel:
    """Only the final model of a train run: the same trainer, initial weights and steps as
    `run_grid`'s final model (`cfg.final_model`), without the k folds before it.

    For what measures a trained model elsewhere (benchmarks/sim2real.py) rather than the model's
    cross-validated accuracy: 1/(k+1) of the training time."""
    h = int(cfg.hidden if hidden is None else hidden)
    dev, dt = device_of(cfg), dtype_of(cfg)
    n_in, n_out = data.x[0].numel(), len(data.classes)
    seed = job_seed(cfg.seed, int(cfg.folds), h)  # fold = k: the final model's weights
    what = f"{cfg.model.name}/{cfg.optim.name}"
    t0 = time.perf_counter()
    if cfg.model.name == "mlp" and cfg.optim.name == "gd":
        # The batched trainer, as run_grid trains the paper's MLP, here with one job.
        r = train_gd([data.x.flatten(1)], [data.t], [Job(0, np.arange(len(data.y)), h, seed)],
                     n_out=n_out, lam=float(cfg.lam), lr=float(cfg.optim.lr), iters=_steps(cfg),
                     log_every=int(cfg.log_every), dtype=dt, device=dev)[0]
        hist = r.history
        _check_finite(hist, what)
        model = MLP.of(r.theta1, r.theta2).to(dev, dt)
    else:
        model = make_model(cfg, h, n_in, n_out, seed).to(dev, dt)
        hist = _fit(cfg, model, data.x.to(dev, dt), data.t.to(dev, dt), None, None)
        _check_finite(hist, what)
    return FinalModel(model.eval(), hist, time.perf_counter() - t0)


def _fit(cfg, model, x, y, val, on_log) -> list[dict]:
    o, lam = cfg.optim, float(cfg.lam)
    hist: list[dict] = []
    for _ in range(int(o.get("passes", 1))):
        if o.name == "gd":
            h = trainers.fit_gd(
                model, x, y, lam, float(o.lr), int(o.iters), int(cfg.log_every), val, on_log
            )
        elif o.name == "cg":
            h = trainers.fit_cg(model, x, y, lam, int(o.iters), val, on_log)
        elif o.name == "lbfgs":
            h = trainers.fit_lbfgs(model, x, y, lam, int(o.iters), int(o.history),
                                   int(o.line_search), val, on_log)
        elif o.name == "adam":
            h = trainers.fit_adam(
                model,
                x,
                y,
                lam,
                float(o.lr),
                int(o.epochs),
                int(o.batch_size),
                int(cfg.seed),
                val,
                on_log,
            )
        else:
            raise UserError(f"optim={o.name!r}: choose gd, cg, lbfgs or adam")
        off = hist[-1]["step"] if hist else 0
        hist += [{**r, "step": r["step"] + off} for r in h]
    return hist


def _run_each(cfg, datas, hiddens, folds) -> dict:
    dev, dt = device_of(cfg), dtype_of(cfg)
    out = {}
    k = len(folds)
    for pre, data in datas.items():
        x, y = data.x.to(dev, dt), data.t.to(dev, dt)  # targets, NaN where unknown
        n_in, n_out = x[0].numel(), len(data.classes)
        everything = np.arange(len(y))
        for h in hiddens:
            t0 = time.perf_counter()
            preds, hists = [], []
            runs = [(f, np.setdiff1d(everything, held), held) for f, held in enumerate(folds)]
            if cfg.final_model:
                runs.append((k, everything, None))
            final_state, final_hist = None, []
            for f, tr, held in tqdm(
                runs,
                desc=f"{cfg.model.name}/{cfg.optim.name} {pre} h{h}",
                disable=not cfg.progress,
                leave=False,
            ):
                model = make_model(cfg, int(h), n_in, n_out, job_seed(cfg.seed, f, h)).to(dev, dt)
                val = None if held is None else (x[held], y[held])
                hist = _fit(cfg, model, x[tr], y[tr], val, None)
                _check_finite(hist, f"{cfg.model.name}/{cfg.optim.name}")
                if held is None:
                    final_state, final_hist = (
                        {k2: v.detach().cpu().float() for k2, v in model.state_dict().items()},
                        hist,
                    )
                    continue
                with torch.no_grad():
                    preds.append(torch.sigmoid(model(x[held])).double().cpu().numpy())
                hists.append(hist)
            out[(pre, h)] = ConfigResult.from_folds(
                pre, h, folds, data.y.numpy(), preds, hists, final_state=final_state,
                final_history=final_hist, seconds=time.perf_counter() - t0,
            )
    return out
