"""The paper's cost, eq. 7-8, as one function.

J = (1/m) sum_i sum_k [ -y_ik log h_ik - (1 - y_ik) log(1 - h_ik) ]
    + lambda / (2m) * (sum of squared non-bias weights of both layers)

with h = sigmoid(z). Written on the logits z: -y log s(z) - (1-y) log(1-s(z)) = softplus(z) - y z,
which is the same number without log(0) when a unit saturates.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def paper_cost(
    logits: torch.Tensor, y: torch.Tensor, weights: list[torch.Tensor], lam: float
) -> torch.Tensor:
    """Eq. 7-8. `y` is (m,) class indices or (m, K) one-hot; `weights` the non-bias weights."""
    m = logits.shape[0]
    if y.ndim == 1:
        y = F.one_hot(y.long(), logits.shape[1]).to(logits.dtype)
    data = (F.softplus(logits) - y * logits).sum() / m
    reg = sum((w * w).sum() for w in weights) * (lam / (2 * m))
    return data + reg
