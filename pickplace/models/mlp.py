"""The paper's network (eq. 9): 400 inputs, one sigmoid hidden layer, K sigmoid outputs.

Weights follow the ex4 exercise the paper builds on: `Theta1` is H x (n_in + 1) and `Theta2` is
K x (H + 1), bias column first. `forward` returns the output pre-activations (logits); the paper's
hypothesis h = sigmoid(logits) and the cost works on logits for numerical safety.
"""

from __future__ import annotations

import torch
from torch import nn

EX4_EPSILON = 0.12  # ex4's randInitializeWeights: uniform in [-0.12, 0.12]


class MLP(nn.Module):
    """400-H-K sigmoid network with ex4-style weight matrices."""

    def __init__(
        self,
        n_in: int = 400,
        hidden: int = 25,
        n_out: int = 2,
        init: str = "ex4",
        generator: torch.Generator | None = None,
    ):
        super().__init__()
        if hidden < 1 or n_in < 1 or n_out < 1:
            raise ValueError(f"MLP sizes must be >= 1, got {n_in}-{hidden}-{n_out}")
        self.theta1 = nn.Parameter(torch.empty(hidden, n_in + 1))
        self.theta2 = nn.Parameter(torch.empty(n_out, hidden + 1))
        self.reset(init, generator)

    def reset(self, init: str = "ex4", generator: torch.Generator | None = None) -> None:
        """ex4: uniform +-0.12 everywhere (biases too); torch: PyTorch's Linear default."""
        with torch.no_grad():
            for t in (self.theta1, self.theta2):
                if init == "ex4":
                    t.uniform_(-EX4_EPSILON, EX4_EPSILON, generator=generator)
                elif init == "torch":
                    bound = 1.0 / (t.shape[1] - 1) ** 0.5
                    t.uniform_(-bound, bound, generator=generator)
                else:
                    raise ValueError(f"init={init!r}: choose 'ex4' or 'torch'")

    @classmethod
    def of(cls, theta1: torch.Tensor, theta2: torch.Tensor) -> MLP:
        """The MLP whose weight matrices these are (ex4's Theta1 (H, n_in + 1), Theta2
        (K, H + 1)), in their dtype and on their device: a trained net, or the reference loop's
        starting point."""
        net = cls(theta1.shape[1] - 1, theta1.shape[0], theta2.shape[0])
        net = net.to(theta1.device, theta1.dtype)
        with torch.no_grad():
            net.theta1.copy_(theta1)
            net.theta2.copy_(theta2)
        return net

    @property
    def hidden(self) -> int:
        return self.theta1.shape[0]

    def hidden_activation(self, x: torch.Tensor) -> torch.Tensor:
        x = x.flatten(1)
        return torch.sigmoid(torch.addmm(self.theta1[:, 0], x, self.theta1[:, 1:].T))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(m, ...) inputs flattened to (m, n_in) -> (m, K) logits."""
        a2 = self.hidden_activation(x)
        return torch.addmm(self.theta2[:, 0], a2, self.theta2[:, 1:].T)

    def non_bias_weights(self) -> list[torch.Tensor]:
        """The weights eq. 8 regularises: every column but the bias column."""
        return [self.theta1[:, 1:], self.theta2[:, 1:]]
