"""The networks: the paper's 400-H-K sigmoid MLP, its cost (eq. 7-8), a small CNN and heatnet.

`build(arch)` is the one place a network is made from its description, for training (from the
config) and for export (from a checkpoint's `arch`), so the two can never build different nets.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from torch import nn

from pickplace.models.cnn import SmallCNN
from pickplace.models.cost import paper_cost
from pickplace.models.heatnet import HeatNet
from pickplace.models.mlp import MLP

__all__ = ["MLP", "HeatNet", "SmallCNN", "build", "paper_cost"]


def build(arch: Mapping[str, Any], **init: Any) -> nn.Module:
    """The network `arch` describes, with fresh weights:
    {"name": "mlp", "n_in", "hidden", "n_out"} | {"name": "cnn", "n_out", "channels", "size"} |
    {"name": "heatnet", "n_out", "channels", "blocks"}. `init` goes to the MLP's initialiser
    (`init=`, `generator=`); the others draw from torch's global generator."""
    name = arch.get("name")
    if name == "mlp":
        return MLP(int(arch["n_in"]), int(arch["hidden"]), int(arch["n_out"]), **init)
    if name == "cnn":
        return SmallCNN(int(arch["n_out"]), tuple(arch["channels"]), int(arch["size"]))
    if name == "heatnet":
        return HeatNet(int(arch["n_out"]), tuple(arch["channels"]), int(arch["blocks"]))
    raise ValueError(f"unknown network {name!r} (mlp, cnn or heatnet)")
