"""Per-model training for what the batched GD does not cover: cg, lbfgs, adam, and the CNN.

All minimise the paper's cost (eq. 7-8) of the model's logits; `y` is (m,) class indices or (m, K)
targets with NaN where unknown (partial labels, `models/cost.py`). Each returns its history as rows
`{"step", "loss", "train_acc", "val_acc"}` like the batched trainer, so logging treats both alike;
accuracy is over the crops that are one of the classes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from pickplace.models.cost import labels_of, paper_cost

Log = Callable[[dict], None]


def accuracy(z: torch.Tensor, y: torch.Tensor) -> float:
    """Share of the crops that are a class (not OTHER) whose largest output is that class."""
    lab = labels_of(y)
    cls = lab >= 0
    return float((z.argmax(1)[cls] == lab[cls]).double().mean()) if bool(cls.any()) else 0.0


# The stall rule (`stalls`): a fit stalled when its loss held still, within STALL_FLAT of its last
# value over its last STALL_ROWS logged rows, far from where a fit gets: its training accuracy at
# most STALL_NEAR above chance, or its loss over STALL_FAR times the lowest final loss of the run's
# fits (same data and settings, other folds). A converged fit has a flat loss too, but at about the
# others' loss and far above chance; a fit still learning has a moving loss (no verdict yet).
STALL_ROWS = 5  # 40 iterations of cg / lbfgs (logged every 10), 400 steps of gd at log_every=100
STALL_FLAT = 1e-3  # a share of the last loss
STALL_NEAR = 0.1  # accuracy (0.1 = 10 points)
STALL_FAR = 2.0  # converged fits of one run end within ~15 % of each other (gd: 0.19-0.22)


def chance(y: np.ndarray) -> float:
    """What always answering the commonest class scores on the crops that are a class: the
    training accuracy of a fit that learned nothing. `y` is (m,) labels, -1 for no class."""
    lab = np.asarray(y)
    counts = np.bincount(lab[lab >= 0])
    return float(counts.max() / counts.sum()) if counts.sum() else 0.0


def _flat_since(hist: list[dict]) -> int | None:
    """Index of the first row from which the loss held within STALL_FLAT of the last, when that
    covers at least the last STALL_ROWS rows; else None."""
    if len(hist) < STALL_ROWS:
        return None
    band = STALL_FLAT * abs(hist[-1]["loss"])
    i = len(hist)
    while i > 0 and abs(hist[i - 1]["loss"] - hist[-1]["loss"]) <= band:
        i -= 1
    return i if len(hist) - i >= STALL_ROWS else None


def stalls(fits: dict[str, list[dict]], chance_acc: float) -> list[dict]:
    """The stalled fits of one run (see STALL_*), `fits` being {name: history}: per stalled fit
    `{"fit", "loss", "step", "train_acc", "best_loss"}`, its flat loss, the first logged step it
    held from, its final training accuracy and the run's lowest final loss; [] when none."""
    ends = [h[-1]["loss"] for h in fits.values() if h]
    best = min(ends, default=0.0)
    out = []
    for name, h in fits.items():
        i = _flat_since(h)
        if i is None:
            continue
        last = h[-1]
        if last["train_acc"] <= chance_acc + STALL_NEAR or last["loss"] > STALL_FAR * best:
            out.append({"fit": name, "loss": last["loss"], "step": h[i]["step"],
                        "train_acc": last["train_acc"], "best_loss": best})
    return out


def _row(step: int, model, x, y, lam, val) -> dict:
    with torch.no_grad():
        z = model(x)
        r = {
            "step": step,
            "loss": float(paper_cost(z, y, model.non_bias_weights(), lam)),
            "train_acc": accuracy(z, y),
        }
        if val is not None:
            r["val_acc"] = accuracy(model(val[0]), val[1])
    return r


def fit_gd(
    model,
    x,
    y,
    lam: float,
    lr: float,
    iters: int,
    log_every: int,
    val=None,
    on_log: Log | None = None,
) -> list[dict]:
    """Plain full-batch gradient descent, one model (used for the CNN with optim=gd)."""
    opt = torch.optim.SGD(model.parameters(), lr=lr)
    hist = []
    for t in range(iters):
        if log_every and t % log_every == 0:
            hist.append(_row(t, model, x, y, lam, val))
            on_log and on_log(hist[-1])
        opt.zero_grad(set_to_none=True)
        paper_cost(model(x), y, model.non_bias_weights(), lam).backward()
        opt.step()
    hist.append(_row(iters, model, x, y, lam, val))
    on_log and on_log(hist[-1])
    return hist


def fit_cg(model, x, y, lam: float, iters: int, val=None, on_log: Log | None = None) -> list[dict]:
    """ex4's fmincg role: Polak-Ribiere conjugate gradients with a Wolfe line search (SciPy's CG).

    SciPy's `minimize(method='CG')` is the same algorithm family, well kept and tested; our part is
    only the cost and its gradient, which come from torch autograd in float64.
    """
    params = list(model.parameters())
    sizes = [p.numel() for p in params]
    dtype = params[0].dtype
    hist: list[dict] = []

    def assign(v: np.ndarray) -> None:
        with torch.no_grad():
            for p, chunk in zip(params, np.split(v, np.cumsum(sizes)[:-1]), strict=True):
                p.copy_(torch.from_numpy(chunk).view(p.shape).to(dtype))

    def fun(v: np.ndarray):
        assign(v)
        model.zero_grad(set_to_none=True)
        j = paper_cost(model(x), y, model.non_bias_weights(), lam)
        j.backward()
        g = np.concatenate([p.grad.detach().double().cpu().numpy().ravel() for p in params])
        return j.item(), g  # item(): float() of a tensor that requires grad warns

    step = [0]

    def callback(v: np.ndarray) -> None:
        step[0] += 1
        if step[0] % 10 == 0:
            assign(v)
            hist.append(_row(step[0], model, x, y, lam, val))
            on_log and on_log(hist[-1])

    import scipy.optimize  # only optim=cg needs it: ~0.4 s off every other training's start

    v0 = np.concatenate([p.detach().double().cpu().numpy().ravel() for p in params])
    res = scipy.optimize.minimize(
        fun, v0, jac=True, method="CG", callback=callback, options={"maxiter": iters, "gtol": 1e-9}
    )
    assign(res.x)
    hist.append(_row(step[0], model, x, y, lam, val))
    on_log and on_log(hist[-1])
    return hist


def fit_lbfgs(
    model,
    x,
    y,
    lam: float,
    iters: int,
    history: int,
    line_search: int,
    val=None,
    on_log: Log | None = None,
) -> list[dict]:
    """Full-batch L-BFGS with a strong-Wolfe line search (torch.optim.LBFGS), one iteration per
    `step` so that every 10th can be logged, each line search given up to `line_search` costs.

    The budget must be explicit: torch's default `max_eval` is `max_iter * 5 // 4`, 1 for one
    iteration, which leaves the line search no evaluation beyond its first trial step. When that
    step raised the cost it returned a step of 0, the state did not change, and every later `step`
    retried the same rejected step: the fit froze near chance after a few iterations."""
    opt = torch.optim.LBFGS(
        model.parameters(), max_iter=1, max_eval=1 + line_search, history_size=history,
        line_search_fn="strong_wolfe",
    )

    def closure():
        opt.zero_grad(set_to_none=True)
        j = paper_cost(model(x), y, model.non_bias_weights(), lam)
        j.backward()
        return j

    hist = []
    for t in range(iters):
        if t % 10 == 0:
            hist.append(_row(t, model, x, y, lam, val))
            on_log and on_log(hist[-1])
        opt.step(closure)
    hist.append(_row(iters, model, x, y, lam, val))
    on_log and on_log(hist[-1])
    return hist


def fit_adam(
    model,
    x,
    y,
    lam: float,
    lr: float,
    epochs: int,
    batch_size: int,
    seed: int,
    val=None,
    on_log: Log | None = None,
) -> list[dict]:
    """Mini-batch Adam on the paper's cost (its lambda scaled per batch, as eq. 8 per m)."""
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    g = torch.Generator().manual_seed(seed)
    n = len(y)
    hist = []
    for ep in range(epochs):
        if ep % max(epochs // 50, 1) == 0:
            hist.append(_row(ep, model, x, y, lam, val))
            on_log and on_log(hist[-1])
        for idx in torch.randperm(n, generator=g).split(batch_size):
            opt.zero_grad(set_to_none=True)
            xb, yb = x[idx.to(x.device)], y[idx.to(y.device)]
            # lambda * b/n makes the batch penalty lambda/(2n)|W|^2: each batch's gradient then
            # estimates the gradient of the full-data cost eq. 7-8.
            j = paper_cost(model(xb), yb, model.non_bias_weights(), lam * len(idx) / n)
            j.backward()
            opt.step()
    hist.append(_row(epochs, model, x, y, lam, val))
    on_log and on_log(hist[-1])
    return hist
