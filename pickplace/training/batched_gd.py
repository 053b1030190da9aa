"""Full-batch gradient descent for many 400-H-K sigmoid MLPs at once (all folds, all hidden sizes).

The paper trains with plain gradient descent: W1 <- W1 - a * (d1' X / m + lam/m * W1). The first
layer only ever moves along the training images, so its pre-activations Q = X W1' (bias apart)
follow their own recursion,

    Q <- c * Q - G @ e,     e = (a/m) * d1,   c = 1 - a*lam/m,   G = X X' (the m x m Gram matrix),

and W1 itself is needed only at the end: W1_T = c^T W1_0 - D' X, with D <- c*D + e.
That is one (m x m) @ (m x H) product per step instead of two (m x 400) ones, for all models of a
fold at once (their hidden units side by side, output weights block-diagonal), and all folds and
preprocessings as one batched product. It is the per-model loop's arithmetic, reordered;
`tests/training/test_batched_gd.py` checks that the two agree to 1e-10 in float64.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F

from pickplace.models.mlp import EX4_EPSILON


@dataclass(frozen=True)
class Job:
    """One model: which data matrix, which of its rows train it (and validate it), H, init seed."""

    data: int
    train: np.ndarray
    hidden: int
    seed: int = 0
    val: np.ndarray | None = None


@dataclass
class Result:
    theta1: torch.Tensor  # H x (D + 1), bias column first (ex4 layout)
    theta2: torch.Tensor  # K x (H + 1)
    history: list[dict] = field(default_factory=list)  # {"step", "loss", "train_acc", "val_acc"}


def ex4_init(job: Job, n_in: int, n_out: int, dtype=torch.float64):
    """A job's initial weights: uniform +-0.12 from its own seed (ex4's randInitializeWeights)."""
    g = torch.Generator().manual_seed(int(job.seed))
    e = EX4_EPSILON
    t1 = torch.empty(job.hidden, n_in + 1, dtype=torch.float64).uniform_(-e, e, generator=g)
    t2 = torch.empty(n_out, job.hidden + 1, dtype=torch.float64).uniform_(-e, e, generator=g)
    return t1.to(dtype), t2.to(dtype)


class _Bin:
    """Blocks of similar size trained together; a block = the jobs sharing data and rows."""

    def __init__(self, blocks, jobs, xs, ys, k, lam, lr, dtype, dev):
        self.blocks, self.jobs, self.k, self.lam, self.lr = blocks, jobs, k, lam, lr
        nb = len(blocks)
        n_max = max(len(jobs[b[0]].train) for b in blocks)
        h_max = max(sum(jobs[i].hidden for i in b) for b in blocks)
        j_max = max(len(b) for b in blocks)
        d_in = xs[0].shape[1]
        kw = dict(dtype=dtype, device=dev)
        z = lambda *s: torch.zeros(*s, **kw)  # noqa: E731
        self.G, self.X = z(nb, n_max, n_max), z(nb, n_max, d_in)
        self.Y, self.row, self.m = z(nb, n_max, j_max * k), z(nb, n_max, 1), z(nb, 1, 1)
        self.W1, self.b1 = z(nb, h_max, d_in), z(nb, 1, h_max)
        self.W2, self.b2 = z(nb, h_max, j_max * k), z(nb, 1, j_max * k)
        self.mask2 = z(nb, h_max, j_max * k)
        self.unit_job = z(nb, h_max, j_max)  # which job each hidden unit belongs to
        self.spans: list[list[tuple[int, int, int]]] = []
        self.Xv, self.Yv, self.rowv = None, None, None
        nv = max((len(jobs[b[0]].val) for b in blocks if jobs[b[0]].val is not None), default=0)
        if nv:
            self.Xv, self.Yv, self.rowv = z(nb, nv, d_in), z(nb, nv, j_max * k), z(nb, nv, 1)
        for bi, b in enumerate(blocks):
            j0 = jobs[b[0]]
            n = len(j0.train)
            xt = xs[j0.data][torch.as_tensor(j0.train)].to(**kw)
            self.X[bi, :n], self.G[bi, :n, :n] = xt, xt @ xt.T
            onehot = F.one_hot(ys[j0.data][torch.as_tensor(j0.train)].long(), k).to(**kw)
            self.Y[bi, :n, : len(b) * k] = onehot.repeat(1, len(b))
            self.row[bi, :n], self.m[bi] = 1, n
            if nv and j0.val is not None and len(j0.val):
                v = torch.as_tensor(j0.val)
                self.Xv[bi, : len(v)] = xs[j0.data][v].to(**kw)
                oh = F.one_hot(ys[j0.data][v].long(), k).to(**kw)
                self.Yv[bi, : len(v), : len(b) * k] = oh.repeat(1, len(b))
                self.rowv[bi, : len(v)] = 1
            h0, sp = 0, []
            for jj, i in enumerate(b):
                t1, t2 = ex4_init(jobs[i], d_in, k, dtype)
                h, cols = jobs[i].hidden, slice(jj * k, (jj + 1) * k)
                self.W1[bi, h0 : h0 + h], self.b1[bi, 0, h0 : h0 + h] = t1[:, 1:], t1[:, 0]
                self.W2[bi, h0 : h0 + h, cols], self.b2[bi, 0, cols] = t2[:, 1:].T, t2[:, 0]
                self.mask2[bi, h0 : h0 + h, cols] = 1
                self.unit_job[bi, h0 : h0 + h, jj] = 1
                sp.append((i, h0, h0 + h))
                h0 += h
            self.spans.append(sp)
        self.Q0 = torch.bmm(self.X, self.W1.transpose(1, 2))
        self.Q, self.D = self.Q0.clone(), torch.zeros_like(self.Q0)
        self.c = 1 - lr * lam / self.m  # the regularised step's weight decay factor
        self.a_m = lr / self.m
        self.Z, self.E = torch.empty_like(self.Q), torch.empty_like(self.Q)  # reused buffers

    def step(self) -> None:
        A = torch.sigmoid(torch.add(self.Q, self.b1, out=self.Z), out=self.Z)
        d3 = (torch.sigmoid(torch.baddbmm(self.b2, A, self.W2)) - self.Y) * self.row
        torch.bmm(d3, self.W2.transpose(1, 2), out=self.E)
        e = torch.ops.aten.sigmoid_backward(self.E, A)  # E * A * (1 - A) in one pass
        gW2 = (torch.bmm(A.transpose(1, 2), d3) + self.lam * self.W2) / self.m * self.mask2
        self.b2 = self.b2 - self.a_m * d3.sum(1, keepdim=True)
        self.b1 = self.b1 - self.a_m * e.sum(1, keepdim=True)
        self.W2 = self.W2 - self.lr * gW2
        e.mul_(self.a_m)
        self.Q.mul_(self.c).baddbmm_(self.G, e, alpha=-1)
        self.D.mul_(self.c).add_(e)

    def evaluate(self, t: int) -> dict[int, dict]:
        """Loss (eq. 7-8) and train / validation accuracy of every job at step t."""
        k = self.k
        ct = self.c**t
        A = torch.sigmoid(self.Q + self.b1)
        Z = torch.baddbmm(self.b2, A, self.W2)
        nb, n, jk = Z.shape
        ce = ((F.softplus(Z) - self.Y * Z) * self.row).sum(1).view(nb, -1, k).sum(2)  # (nb, J)
        # Squared first-layer weights per unit at step t from the recursion's own terms.
        w1sq = (
            (ct * ct)[:, :, 0] * (self.W1 * self.W1).sum(2)
            - 2 * ct[:, :, 0] * (self.Q0 * self.D).sum(1)
            + (self.D * torch.bmm(self.G, self.D)).sum(1)
        )
        reg = torch.bmm((w1sq + (self.W2 * self.W2).sum(2))[:, None], self.unit_job)[:, 0]
        m = self.m[:, :, 0]
        loss = ce / m + reg * self.lam / (2 * m)
        train_acc = self._accuracy(Z, self.Y, self.row)
        val_acc = None
        if self.Xv is not None:
            qv = ct * torch.bmm(self.Xv, self.W1.transpose(1, 2)) - torch.bmm(
                torch.bmm(self.Xv, self.X.transpose(1, 2)), self.D
            )
            zv = torch.baddbmm(self.b2, torch.sigmoid(qv + self.b1), self.W2)
            val_acc = self._accuracy(zv, self.Yv, self.rowv)
        out = {}
        loss, train_acc = loss.cpu().tolist(), train_acc.cpu().tolist()
        val_acc = None if val_acc is None else val_acc.cpu().tolist()
        for bi, sp in enumerate(self.spans):
            for jj, (i, _, _) in enumerate(sp):
                r = {"step": t, "loss": loss[bi][jj], "train_acc": train_acc[bi][jj]}
                if val_acc is not None and self.jobs[i].val is not None:
                    r["val_acc"] = val_acc[bi][jj]
                out[i] = r
        return out

    def _accuracy(self, Z, Y, row) -> torch.Tensor:
        nb, n, jk = Z.shape
        k = self.k
        right = (Z.view(nb, n, -1, k).argmax(3) == Y.view(nb, n, -1, k).argmax(3)) * row
        return right.sum(1) / row.sum(1).clamp(min=1)

    def unpack(self, t: int) -> dict[int, tuple[torch.Tensor, torch.Tensor]]:
        """Each job's final Theta1, Theta2 in the ex4 layout."""
        W1T = self.c**t * self.W1 - torch.bmm(self.D.transpose(1, 2), self.X)
        out = {}
        for bi, sp in enumerate(self.spans):
            for jj, (i, h0, h1) in enumerate(sp):
                cols = slice(jj * self.k, (jj + 1) * self.k)
                t1 = torch.cat([self.b1[bi, 0, h0:h1, None], W1T[bi, h0:h1]], 1)
                t2 = torch.cat([self.b2[bi, 0, cols, None], self.W2[bi, h0:h1, cols].T], 1)
                out[i] = (t1.cpu(), t2.cpu())
        return out


def _bins(jobs: list[Job], slack: float = 1.15) -> list[list[list[int]]]:
    """Blocks (jobs sharing data and rows), binned so padding never costs more than `slack`."""
    keys: dict[tuple, list[int]] = {}
    for i, j in enumerate(jobs):
        keys.setdefault((j.data, j.train.tobytes()), []).append(i)
    blocks = sorted(keys.values(), key=lambda b: len(jobs[b[0]].train))
    bins: list[list[list[int]]] = []
    for b in blocks:
        if bins and len(jobs[b[0]].train) <= slack * len(jobs[bins[-1][0][0]].train):
            bins[-1].append(b)
        else:
            bins.append([b])
    return bins


def train_gd(
    xs: list[torch.Tensor],
    ys: list[torch.Tensor],
    jobs: list[Job],
    n_out: int,
    lam: float,
    lr: float,
    iters: int,
    log_every: int = 0,
    dtype: torch.dtype = torch.float32,
    device: str | torch.device = "cpu",
    on_log: Callable[[int, list[dict]], None] | None = None,
) -> list[Result]:
    """Train every job with `iters` full-batch GD steps on the paper's cost (eq. 7-8).

    `xs[d]` is an (n, D) input matrix, `ys[d]` its (n,) class indices. `on_log(step, rows)` gets
    one row per job (`step`, `loss`, `train_acc`, `val_acc` when the job has validation rows)
    every `log_every` steps and after the last.
    """
    dev = torch.device(device)
    bins = [_Bin(b, jobs, xs, ys, n_out, lam, lr, dtype, dev) for b in _bins(jobs)]
    history: list[list[dict]] = [[] for _ in jobs]

    def log(t: int) -> None:
        rows: dict[int, dict] = {}
        for b in bins:
            rows.update(b.evaluate(t))
        for i, r in rows.items():
            history[i].append(r)
        if on_log:
            on_log(t, [rows[i] for i in range(len(jobs))])

    for t in range(iters):
        if log_every and t % log_every == 0:
            log(t)
        for b in bins:
            b.step()
    log(iters)
    weights: dict[int, tuple] = {}
    for b in bins:
        weights.update(b.unpack(iters))
    return [Result(*weights[i], history[i]) for i in range(len(jobs))]
