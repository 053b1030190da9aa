"""HeatNet: a small fully convolutional centre-heatmap detector (CenterNet-style), plain torch.

An RGB frame at the net's scale (N, 3, H, W) in [0, 1], H and W multiples of 16, gives at 1/4
resolution `heat` (N, K, H/4, W/4), each class's centre probability, and `reg` (N, 6, H/4, W/4):
the centre's offset within its cell, log box width and height in input pixels, sin 2θ and cos 2θ
(`vision/heatmap.py` builds the targets and decodes). A tiny U-Net: down to 1/16 for context
(a lead tangle or a tray rim is told from a part by its surroundings), back up to 1/4 with skips.
Depthwise-separable convolutions past the stem keep a 1280x720 frame within ~20 ms on one core.
"""

from __future__ import annotations

import math

import torch
from torch import nn

PRIOR = 0.01  # the heat head starts out predicting "no centre" almost everywhere (CenterNet)


def _conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


class _Sep(nn.Module):
    """Depthwise 3x3 then pointwise 1x1 (MobileNet), residual when the shape allows."""

    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(cin, cin, 3, stride, 1, groups=cin, bias=False), nn.BatchNorm2d(cin),
            nn.ReLU(inplace=True),
            nn.Conv2d(cin, cout, 1, bias=False), nn.BatchNorm2d(cout),
        )
        self.skip = stride == 1 and cin == cout
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.body(x)
        return self.act(y + x if self.skip else y)


class HeatNet(nn.Module):
    """Stem to 1/4, two stages to 1/8 and 1/16, upsampled back to 1/4 with skips; one head."""

    def __init__(self, n_classes: int = 2, channels: tuple[int, int, int, int] = (16, 32, 64, 96),
                 blocks: int = 2):
        super().__init__()
        c0, c1, c2, c3 = channels
        self.stem = nn.Sequential(_conv(3, c0, 2), _conv(c0, c1, 2), _Sep(c1, c1))
        self.down8 = nn.Sequential(_Sep(c1, c2, 2), *[_Sep(c2, c2) for _ in range(blocks)])
        self.down16 = nn.Sequential(_Sep(c2, c3, 2), *[_Sep(c3, c3) for _ in range(blocks)])
        self.lat16 = nn.Conv2d(c3, c2, 1)
        self.fuse8 = _Sep(c2, c2)
        self.lat8 = nn.Conv2d(c2, c1, 1)
        self.fuse4 = nn.Sequential(_Sep(c1, c1), _Sep(c1, c1))
        self.head = nn.Conv2d(c1, n_classes + 6, 1)
        self.n_classes = n_classes
        with torch.no_grad():  # heat logits start at the prior; regressions at zero
            self.head.bias.zero_()
            self.head.bias[:n_classes] = -math.log((1 - PRIOR) / PRIOR)
            self.head.weight.mul_(0.1)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Heat logits (N, K, h, w) and regressions (N, 6, h, w) for frames (N, 3, H, W)."""
        f4 = self.stem(x)
        f8 = self.down8(f4)
        f16 = self.down16(f8)
        up = nn.functional.interpolate(self.lat16(f16), scale_factor=2.0, mode="nearest")
        f8 = self.fuse8(f8 + up)
        up = nn.functional.interpolate(self.lat8(f8), scale_factor=2.0, mode="nearest")
        out = self.head(self.fuse4(f4 + up))
        return out[:, : self.n_classes], out[:, self.n_classes :]


class HeatNetOutputs(nn.Module):
    """What the deployed graph computes: sigmoid heat and the raw regressions."""

    def __init__(self, net: HeatNet):
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z, reg = self.net(x)
        return torch.sigmoid(z), reg


def focal_loss(z: torch.Tensor, heat: torch.Tensor, channel_mask: torch.Tensor,
               keep: torch.Tensor | None = None) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss of heat logits z against Gaussian targets (N, K, h,
    w); negatives count only in channels whose frame labels the class (channel_mask (N, K)) and
    outside the boxes unsure of it (keep (N, K, h, w), 0 there). Normalised by the number of
    peaks, so a frame with many parts weighs as many."""
    p = torch.sigmoid(z).clamp(1e-4, 1 - 1e-4)
    pos = heat.eq(1).float()
    neg_w = (1 - heat).pow(4) * (1 - pos) * channel_mask[:, :, None, None]
    if keep is not None:
        neg_w = neg_w * keep
    lpos = -(torch.log(p) * (1 - p).pow(2) * pos).sum()
    lneg = -(torch.log(1 - p) * p.pow(2) * neg_w).sum()
    return (lpos + lneg) / pos.sum().clamp(min=1.0)


def reg_loss(reg: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, angle_mask: torch.Tensor
             ) -> dict[str, torch.Tensor]:
    """L1 losses at the centre cells: offset, log size, and the doubled angle where known."""
    n = mask.sum().clamp(min=1.0)
    na = angle_mask.sum().clamp(min=1.0)
    d = (reg - target).abs()
    m, ma = mask[:, None], angle_mask[:, None]
    return {
        "offset": (d[:, 0:2] * m).sum() / n,
        "size": (d[:, 2:4] * m).sum() / n,
        "angle": (d[:, 4:6] * ma).sum() / na,
    }
