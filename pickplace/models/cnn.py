"""A small CNN for 20x20 crops: the beyond-the-paper comparison to the MLP."""

from __future__ import annotations

import torch
from torch import nn


class SmallCNN(nn.Module):
    """Two 3x3 conv blocks (16, 32 channels) and a linear head: ~20k weights, still CPU-cheap."""

    def __init__(self, n_out: int = 2, channels: tuple[int, int] = (16, 32), size: int = 20):
        super().__init__()
        c1, c2 = channels
        self.features = nn.Sequential(
            nn.Conv2d(1, c1, 3, padding=1),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Conv2d(c1, c2, 3, padding=1),
            nn.ReLU(),
            nn.MaxPool2d(2),
        )
        self.head = nn.Linear(c2 * (size // 4) ** 2, n_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim == 2:  # flattened crops, as the MLP takes them
            side = int(round(x.shape[1] ** 0.5))
            x = x.view(-1, 1, side, side)
        return self.head(self.features(x).flatten(1))

    def non_bias_weights(self) -> list[torch.Tensor]:
        return [m.weight for m in self.modules() if isinstance(m, nn.Conv2d | nn.Linear)]
