"""The paper's cost, eq. 7-8, as one function, with targets that may be unknown.

J = (1/m) sum_i sum_k [ -y_ik log h_ik - (1 - y_ik) log(1 - h_ik) ]
    + lambda / (2m) * (sum of squared non-bias weights of both layers)

with h = sigmoid(z). Written on the logits z: -y log s(z) - (1-y) log(1-s(z)) = softplus(z) - y z,
which is the same number without log(0) when a unit saturates.

Partial labels (the "federated" loss of LVIS-style detection): each output is its own binary
cross-entropy, so a (crop, class) pair whose target is unknown (NaN: a blob on a frame that does
not label that class) is simply left out of the sum. The sum is normalised by the known pairs
over K, the number of crops it is worth; with every target known that is m, today's cost exactly.
The regulariser keeps its lambda / (2m) over all m crops.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def targets_of(y: torch.Tensor, k: int, dtype: torch.dtype) -> torch.Tensor:
    """(m, K) targets 1/0/NaN from (m,) class indices (every target known) or (m, K) targets."""
    if y.ndim == 1:
        return F.one_hot(y.long(), k).to(dtype)
    return y.to(dtype)


def labels_of(t: torch.Tensor) -> torch.Tensor:
    """(m,) the class whose target is 1, or -1 for a crop that is no class (or not known)."""
    if t.ndim == 1:
        return t.long()
    pos = torch.nan_to_num(t, nan=0.0)
    return torch.where(pos.max(1).values >= 1, pos.argmax(1), -1)


def paper_cost(
    logits: torch.Tensor, y: torch.Tensor, weights: list[torch.Tensor], lam: float
) -> torch.Tensor:
    """Eq. 7-8. `y` is (m,) class indices or (m, K) targets with NaN where unknown; `weights` the
    non-bias weights."""
    m, k = logits.shape
    t = targets_of(y, k, logits.dtype)
    known = ~torch.isnan(t)
    per = F.softplus(logits) - torch.nan_to_num(t, nan=0.0) * logits
    data = torch.where(known, per, 0.0).sum() / (known.sum() / k).clamp(min=1)
    reg = sum((w * w).sum() for w in weights) * (lam / (2 * m))
    return data + reg
