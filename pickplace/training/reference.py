"""The plain per-model loop the batched trainer must equal: autograd on eq. 7-8, one model."""

from __future__ import annotations

import torch

from pickplace.models.cost import paper_cost
from pickplace.models.mlp import MLP


def gd_one(
    x: torch.Tensor,
    y: torch.Tensor,
    theta1: torch.Tensor,
    theta2: torch.Tensor,
    lam: float,
    lr: float,
    iters: int,
) -> MLP:
    """Full-batch gradient descent from the given weights, exactly as the paper describes."""
    net = MLP.of(theta1, theta2)
    opt = torch.optim.SGD(net.parameters(), lr=lr)
    for _ in range(iters):
        opt.zero_grad(set_to_none=True)
        paper_cost(net(x), y, net.non_bias_weights(), lam).backward()
        opt.step()
    return net
