"""Full-batch gradient descent for many 400-H-K sigmoid MLPs at once (all folds, all hidden sizes).

The paper trains with plain gradient descent: W1 <- W1 - a * (d1' X / m + lam/m * W1). Many models
are trained side by side as one batched program: the hidden units of several models next to each
other, their output weights block-diagonal, each model's cost counting only its own training rows
(a row mask per model). Two choices make it fast, both the per-model loop's arithmetic reordered
(`tests/training/test_batched_gd.py` checks every combination against it to 1e-10 in float64):

- the step. *direct*: the m x 400 products Z = X W1' and e' X, 4*m*400*H flops a step. *Gram*:
  the first layer only ever moves along the training images, so its pre-activations Q = X W1'
  follow their own recursion,

      Q <- c * Q - G @ e,     e = (a/m) * d1,   c = 1 - a*lam/m,   G = X X' (m x m),

  and W1 is rebuilt only at the end (W1_T = c^T W1_0 - D' X, D <- c*D + e): 2*m*m*H flops, cheaper
  while m < 2 * 400. Each bin takes the cheaper.
- the layout. *per fold*: one block per set of training rows (the folds of a k-fold CV), so each
  block is as small as its fold. *shared*: every model of one data matrix in one block over all its
  rows (validation rows included, masked out of the cost), so that narrow models (H = 25) make one
  wide product instead of many thin ones, which run far below the machine's matmul speed.
  `plan` picks per data matrix the layout with the fewer flops, counting a product's width
  rounded up to the 64 columns a matmul kernel works in.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F

from pickplace.errors import UserError
from pickplace.models.cost import targets_of
from pickplace.models.mlp import EX4_EPSILON

KERNEL_COLS = 64  # a product narrower than this costs about as much as one this wide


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


@dataclass(frozen=True)
class Block:
    """Jobs trained on the rows `rows` of one data matrix, each with its own mask of them."""

    jobs: list[int]
    rows: np.ndarray


def ex4_init(job: Job, n_in: int, n_out: int, dtype=torch.float64):
    """A job's initial weights: uniform +-0.12 from its own seed (ex4's randInitializeWeights)."""
    g = torch.Generator().manual_seed(int(job.seed))
    e = EX4_EPSILON
    t1 = torch.empty(job.hidden, n_in + 1, dtype=torch.float64).uniform_(-e, e, generator=g)
    t2 = torch.empty(n_out, job.hidden + 1, dtype=torch.float64).uniform_(-e, e, generator=g)
    return t1.to(dtype), t2.to(dtype)


def _sigmoid_backward(grad: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """grad * y * (1 - y) in one pass, written over grad."""
    return torch.ops.aten.sigmoid_backward.grad_input(grad, y, grad_input=grad)


def _renorm_every(c_min: float) -> int:
    """Steps between folding the decay back in: c^-steps stays <= 2 (at most 256 steps)."""
    return 256 if c_min >= 1 else max(1, min(256, int(math.log(0.5) / math.log(c_min))))


def step_flops(m: int, d: int, h: int) -> tuple[int, int]:
    """(Gram, direct) flops of the first layer's products in one step of an m-row, H-unit block."""
    w = math.ceil(h / KERNEL_COLS) * KERNEL_COLS
    return 2 * m * m * w, 4 * m * d * w


class _Bin:
    """Blocks of similar size trained together as one batched program."""

    def __init__(self, blocks: list[Block], jobs, xs, ys, k, lam, lr, dtype, dev, gram: bool):
        self.blocks, self.jobs, self.k, self.lam, self.lr = blocks, jobs, k, lam, lr
        self.gram = gram
        nb = len(blocks)
        n_max, h_max, j_max = _bin_shape(blocks, jobs)
        # Units padded to a multiple of 32: matmul kernels run ~20 % faster on 224 than on 215
        # columns (padded units have no output weights, so they never move).
        h_max = -(-h_max // 32) * 32
        d_in = xs[0].shape[1]
        kw = dict(dtype=dtype, device=dev)
        z = lambda *s: torch.zeros(*s, **kw)  # noqa: E731
        self.X, self.Y = z(nb, n_max, d_in), z(nb, n_max, j_max * k)
        self.row = z(nb, n_max, j_max)  # a job's training rows
        self.vin = z(nb, n_max, j_max)  # a job's validation rows inside X (shared layout)
        # Padding (a block with fewer jobs or units than the bin) counts no rows: no step, no decay.
        self.m_job = torch.full((nb, 1, j_max), math.inf, **kw)
        self.m_unit = torch.full((nb, 1, h_max), math.inf, **kw)
        self.W1, self.b1 = z(nb, h_max, d_in), z(nb, 1, h_max)
        self.W2, self.b2 = z(nb, h_max, j_max * k), z(nb, 1, j_max * k)
        self.mask2 = z(nb, h_max, j_max * k)
        self.unit_job = z(nb, h_max, j_max)  # which job each hidden unit belongs to
        self.spans: list[list[tuple[int, int, int]]] = []
        self.has_val: list[list[bool]] = []
        # Validation rows outside X (per-fold layout: a block's jobs share their held-out rows).
        self.Xv, self.Yv, self.rowv = None, None, None
        outside = [self._outside_val(b) for b in blocks]
        nv = max((len(v) for v in outside), default=0)
        if nv:
            self.Xv, self.Yv, self.rowv = z(nb, nv, d_in), z(nb, nv, j_max * k), z(nb, nv, 1)
        self.known = z(nb, n_max, k)  # which (row, class) targets are known (partial labels)
        self.is_cls = z(nb, n_max, 1)  # rows that are one of the classes: accuracy counts them
        self.is_clsv = None if self.Xv is None else z(nb, self.Xv.shape[1], 1)
        self.m_data = torch.full((nb, 1, j_max), math.inf, **kw)  # known pairs / K, per job
        # Targets once per data matrix, not per block.
        targets = {d: _targets(ys[d], k, kw) for d in {jobs[b.jobs[0]].data for b in blocks}}
        for bi, b in enumerate(blocks):
            data = jobs[b.jobs[0]].data
            n = len(b.rows)
            self.X[bi, :n] = xs[data][torch.as_tensor(b.rows)].to(**kw)
            t, known = targets[data]
            rows = torch.as_tensor(b.rows)
            self.Y[bi, :n, : len(b.jobs) * k] = t[rows].repeat(1, len(b.jobs))
            self.known[bi, :n] = known[rows]
            self.is_cls[bi, :n, 0] = (t[rows].max(1).values >= 1).to(dtype)
            if len(outside[bi]):
                v = torch.as_tensor(outside[bi])
                self.Xv[bi, : len(v)] = xs[data][v].to(**kw)
                self.Yv[bi, : len(v), : len(b.jobs) * k] = t[v].repeat(1, len(b.jobs))
                self.rowv[bi, : len(v)] = 1
                self.is_clsv[bi, : len(v), 0] = (t[v].max(1).values >= 1).to(dtype)
            h0, sp, hv = 0, [], []
            for jj, i in enumerate(b.jobs):
                job = jobs[i]
                self.row[bi, :n, jj] = torch.as_tensor(np.isin(b.rows, job.train), **kw)
                if not len(outside[bi]) and job.val is not None:
                    self.vin[bi, :n, jj] = torch.as_tensor(np.isin(b.rows, job.val), **kw)
                hv.append(job.val is not None and len(job.val) > 0)
                m = float(len(job.train))
                # Eq. 7-8 over the known pairs: their count over K is what m is to the full cost.
                self.m_data[bi, 0, jj] = float(
                    (self.known[bi, :n] * self.row[bi, :n, jj, None]).sum()) / k
                t1, t2 = ex4_init(job, d_in, k, dtype)
                h, cols = job.hidden, slice(jj * k, (jj + 1) * k)
                self.W1[bi, h0 : h0 + h], self.b1[bi, 0, h0 : h0 + h] = t1[:, 1:], t1[:, 0]
                self.W2[bi, h0 : h0 + h, cols], self.b2[bi, 0, cols] = t2[:, 1:].T, t2[:, 0]
                self.mask2[bi, h0 : h0 + h, cols] = 1
                self.unit_job[bi, h0 : h0 + h, jj] = 1
                self.m_job[bi, 0, jj], self.m_unit[bi, 0, h0 : h0 + h] = m, m
                sp.append((i, h0, h0 + h))
                h0 += h
            self.spans.append(sp)
            self.has_val.append(hv)
        # Per output column: its job's row mask (times the known targets) and counts.
        self.row_col = self.row.repeat_interleave(k, dim=2) * self.known.repeat(1, 1, j_max)
        self.m_col = self.m_job.repeat_interleave(k, dim=2)
        m_data_col = self.m_data.repeat_interleave(k, dim=2)
        # The regularised step's weight decay factors, per unit and per output column.
        self.c, self.c_col = 1 - lr * lam / self.m_unit, 1 - lr * lam / self.m_col
        if bool((self.c <= 0).any()):
            raise UserError(f"optim.lr={lr:g} x lam={lam:g} is at least the number of training "
                            "crops: each step would decay the weights by 100 % or more")
        self.c64 = self.c.double()
        self.a_col = lr / m_data_col  # the data term's rate; the decay's is lr / m (crops)
        self.r_col = lr / self.m_col
        if gram:
            self.G = torch.bmm(self.X, self.X.transpose(1, 2))
            self.Q0 = torch.bmm(self.X, self.W1.transpose(1, 2))
            # Q = c^tau * P and D = c^tau * R: the decay becomes a per-unit scale instead of two
            # full passes a step; folded back into P and R every `renorm` steps (c^-tau <= 2).
            self.P, self.R = self.Q0.clone(), torch.zeros_like(self.Q0)
            self.tau, self.renorm = 0, _renorm_every(float(self.c64.min()))
            # c^j for j = 0..renorm, exact in float64, so that a step only indexes them; and
            # a / c^(j+1) per output column, the factor that scales e up.
            j = torch.arange(self.renorm + 1, dtype=torch.float64).view(-1, 1, 1, 1)
            self.pows = (self.c64[None] ** j).to(dtype)
            self.up = (self.a_col.double()[None] / self.c_col.double()[None] ** (j + 1)).to(dtype)
        self.decay2 = 1 - self.r_col * lam * self.mask2  # the output layer's weight decay
        self.Z = torch.empty(nb, n_max, h_max, **kw)  # reused buffers
        self.E = torch.empty_like(self.Z)

    def _scale(self, power: int) -> torch.Tensor:
        """c ** power per unit, exact in float64 (any power; a step uses the tabled `pows`)."""
        return (self.c64**power).to(self.c.dtype)

    def _qd(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The recursion's Q and D now (Gram step)."""
        s = self.pows[self.tau]
        return s * self.P, s * self.R

    def _outside_val(self, b: Block) -> np.ndarray:
        v = self.jobs[b.jobs[0]].val
        if v is None or np.isin(v, b.rows).all():
            return np.empty(0, np.int64)
        return v

    def step(self) -> None:
        # In place where it can be: a step is ~20 small tensor calls, and each call costs.
        if self.gram:
            pre = torch.addcmul(self.b1, self.P, self.pows[self.tau], out=self.Z)
        else:
            pre = torch.baddbmm(self.b1, self.X, self.W1.transpose(1, 2), out=self.Z)
        A = torch.sigmoid(pre, out=self.Z)
        d3 = torch.sigmoid(torch.baddbmm(self.b2, A, self.W2)).sub_(self.Y).mul_(self.row_col)
        d3a = d3 * self.a_col  # the rate over m, per job: e comes out of E already scaled
        # Gram: e is made c^-(tau+1) times larger, so that P and R need no decay pass.
        d3e = d3.mul_(self.up[self.tau]) if self.gram else d3a
        torch.bmm(d3e, self.W2.transpose(1, 2), out=self.E)
        e = _sigmoid_backward(self.E, A)  # E * A * (1 - A), into E
        self.W2.mul_(self.decay2).addcmul_(torch.bmm(A.transpose(1, 2), d3a), self.mask2,
                                           value=-1)
        self.b2.sub_(d3a.sum(1, keepdim=True))
        if self.gram:
            self.b1.addcmul_(self.pows[self.tau + 1], e.sum(1, keepdim=True), value=-1)
            self.P.baddbmm_(self.G, e, alpha=-1)
            self.R.add_(e)
            self.tau += 1
            if self.tau == self.renorm:
                self.P.mul_(self.pows[self.tau])
                self.R.mul_(self.pows[self.tau])
                self.tau = 0
        else:
            self.b1.sub_(e.sum(1, keepdim=True))
            self.W1.mul_(self.c.transpose(1, 2)).baddbmm_(e.transpose(1, 2), self.X, alpha=-1)

    def evaluate(self, t: int) -> dict[int, dict]:
        """Loss (eq. 7-8) and train / validation accuracy of every job at step t."""
        k = self.k
        if self.gram:
            ct = self._scale(t)
            Q, D = self._qd()
            A = torch.sigmoid(Q + self.b1)
            # Squared first-layer weights per unit at step t from the recursion's own terms.
            w1sq = (
                (ct * ct)[:, 0] * (self.W1 * self.W1).sum(2)
                - 2 * ct[:, 0] * (self.Q0 * D).sum(1)
                + (D * torch.bmm(self.G, D)).sum(1)
            )
        else:
            A = torch.sigmoid(torch.baddbmm(self.b1, self.X, self.W1.transpose(1, 2)))
            w1sq = (self.W1 * self.W1).sum(2)
        Z = torch.baddbmm(self.b2, A, self.W2)
        nb = Z.shape[0]
        ce = ((F.softplus(Z) - self.Y * Z) * self.row_col).sum(1).view(nb, -1, k).sum(2)
        reg = torch.bmm((w1sq + (self.W2 * self.W2).sum(2))[:, None], self.unit_job)[:, 0]
        m = self.m_job[:, 0]
        loss = ce / self.m_data[:, 0] + reg * self.lam / (2 * m)
        train_acc = self._accuracy(Z, self.Y, self.row * self.is_cls)
        val_acc = self._accuracy(Z, self.Y, self.vin * self.is_cls)
        if self.Xv is not None:
            if self.gram:
                qv = ct * torch.bmm(self.Xv, self.W1.transpose(1, 2)) - torch.bmm(
                    torch.bmm(self.Xv, self.X.transpose(1, 2)), D
                )
            else:
                qv = torch.bmm(self.Xv, self.W1.transpose(1, 2))
            zv = torch.baddbmm(self.b2, torch.sigmoid(qv + self.b1), self.W2)
            rowv = (self.rowv * self.is_clsv).expand(-1, -1, self.row.shape[2])
            outside = self.rowv.sum((1, 2)) > 0
            val_acc = torch.where(outside[:, None], self._accuracy(zv, self.Yv, rowv), val_acc)
        out = {}
        loss, train_acc = loss.cpu().tolist(), train_acc.cpu().tolist()
        val_acc = val_acc.cpu().tolist()
        for bi, sp in enumerate(self.spans):
            for jj, (i, _, _) in enumerate(sp):
                r = {"step": t, "loss": loss[bi][jj], "train_acc": train_acc[bi][jj]}
                if self.has_val[bi][jj]:
                    r["val_acc"] = val_acc[bi][jj]
                out[i] = r
        return out

    def _accuracy(self, Z, Y, row) -> torch.Tensor:
        """Per job (nb, J): the share of its masked rows classified right."""
        nb, n, _ = Z.shape
        k = self.k
        right = (Z.view(nb, n, -1, k).argmax(3) == Y.view(nb, n, -1, k).argmax(3)) * row
        return right.sum(1) / row.sum(1).clamp(min=1)

    def unpack(self, t: int) -> dict[int, tuple[torch.Tensor, torch.Tensor]]:
        """Each job's final Theta1, Theta2 in the ex4 layout."""
        if self.gram:
            ct = self._scale(t).transpose(1, 2)
            W1T = ct * self.W1 - torch.bmm(self._qd()[1].transpose(1, 2), self.X)
        else:
            W1T = self.W1
        out = {}
        for bi, sp in enumerate(self.spans):
            for jj, (i, h0, h1) in enumerate(sp):
                cols = slice(jj * self.k, (jj + 1) * self.k)
                t1 = torch.cat([self.b1[bi, 0, h0:h1, None], W1T[bi, h0:h1]], 1)
                t2 = torch.cat([self.b2[bi, 0, cols, None], self.W2[bi, h0:h1, cols].T], 1)
                out[i] = (t1.cpu(), t2.cpu())
        return out


def _targets(y: torch.Tensor, k: int, kw: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """(n, K) targets with unknowns as 0, and (n, K) 1/0 known mask, from class indices or
    (n, K) targets with NaN where unknown (the cost's own reading, `targets_of`)."""
    t = targets_of(y, k, kw["dtype"]).to(kw["device"])
    known = ~torch.isnan(t)
    return torch.nan_to_num(t, nan=0.0), known.to(t.dtype)


def _bin_shape(bin_: list[Block], jobs: list[Job]) -> tuple[int, int, int]:
    """(rows, hidden units, jobs) of a bin's largest block: what every block is padded to."""
    return (max(len(b.rows) for b in bin_),
            max(sum(jobs[i].hidden for i in b.jobs) for b in bin_),
            max(len(b.jobs) for b in bin_))


def _binned(blocks: list[Block], slack: float = 1.15) -> list[list[Block]]:
    """Blocks sorted by row count and binned so that padding never costs more than `slack`."""
    blocks = sorted(blocks, key=lambda b: len(b.rows))
    bins: list[list[Block]] = []
    for b in blocks:
        if bins and len(b.rows) <= slack * len(bins[-1][0].rows):
            bins[-1].append(b)
        else:
            bins.append([b])
    return bins


def _bin_cost(bin_: list[Block], jobs, d: int) -> tuple[int, bool]:
    """(flops per step, use Gram) of one bin: every block padded to the bin's largest."""
    m, h, _ = _bin_shape(bin_, jobs)
    gram, direct = step_flops(m, d, h)
    return len(bin_) * min(gram, direct), gram <= direct


def plan(jobs: list[Job], d: int, layout: str = "auto", step: str = "auto"):
    """Bins of blocks and, per bin, whether it takes the Gram step. `layout`: auto | fold |
    shared; `step`: auto | gram | direct (tests and benchmarks force them)."""
    by_data: dict[int, list[int]] = {}
    for i, j in enumerate(jobs):
        by_data.setdefault(j.data, []).append(i)
    per_fold: list[list[Block]] = []
    shared: list[list[Block]] = []
    for idx in by_data.values():
        rows: dict[bytes, list[int]] = {}
        for i in idx:
            rows.setdefault(jobs[i].train.tobytes(), []).append(i)
        per_fold.append([Block(b, np.sort(jobs[b[0]].train)) for b in rows.values()])
        used = [jobs[i].train for i in idx] + [jobs[i].val for i in idx if jobs[i].val is not None]
        shared.append([Block(idx, np.unique(np.concatenate(used)))])
    chosen: list[Block] = []
    for fold_blocks, shared_blocks in zip(per_fold, shared, strict=True):
        cost = {name: sum(_bin_cost(b, jobs, d)[0] for b in _binned(bl))
                for name, bl in (("fold", fold_blocks), ("shared", shared_blocks))}
        pick = layout if layout != "auto" else min(cost, key=cost.get)
        chosen += fold_blocks if pick == "fold" else shared_blocks
    out = []
    for b in _binned(chosen):
        use_gram = _bin_cost(b, jobs, d)[1] if step == "auto" else step == "gram"
        out.append((b, use_gram))
    return out


def matmul_flops(jobs: list[Job], d: int, k: int, layout: str = "auto", step: str = "auto") -> int:
    """Flops of one training step's products as planned, for the trainer's achieved GFLOP/s
    (benchmarks/train.py): rows padded to each bin's largest block, the models' own hidden units
    (not the padding to 32 columns, which is no work the models need)."""
    total = 0
    for bin_, gram in plan(jobs, d, layout, step):
        m, h, j = _bin_shape(bin_, jobs)
        jk = j * k
        first = 2 * m * m * h if gram else 4 * m * d * h  # Q update, or Z = X W1' and e' X
        total += len(bin_) * (first + 3 * 2 * m * h * jk)  # A W2, d3 W2', A' d3
    return total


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
    layout: str = "auto",
    step: str = "auto",
) -> list[Result]:
    """Train every job with `iters` full-batch GD steps on the paper's cost (eq. 7-8).

    `xs[d]` is an (n, D) input matrix, `ys[d]` its (n,) class indices or (n, K) targets 1/0 with
    NaN where unknown (partial labels: those pairs leave the cost, `models/cost.py`).
    `on_log(step, rows)` gets one row per job (`step`, `loss`, `train_acc`, `val_acc` when the
    job has validation rows) every `log_every` steps and after the last. `layout` and `step`
    force the batching (see the module's docstring); the default picks the cheaper.
    """
    dev = torch.device(device)
    d = xs[0].shape[1]
    bins = [_Bin(b, jobs, xs, ys, n_out, lam, lr, dtype, dev, g)
            for b, g in plan(jobs, d, layout, step)]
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
