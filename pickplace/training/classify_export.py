"""A classifier's export (task=classify), for the one exporter (training/export.py).

The graph takes `crops` N x 1 x S x S in [0, 1] and gives `probs` N x K, the paper's sigmoid
outputs. Beside model.onnx the folder gets `model.ts` (TorchScript) and, for the MLP, the
paper-style weight files `Theta1.txt` / `Theta2.txt` (ex4 layout, bias column first).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import torch

from pickplace.training import checkpoint
from pickplace.training.export import Graph

PARITY_TOL = 1e-5


class Probs(torch.nn.Module):
    """What the deployed graph computes: h = sigmoid(logits) of a (N, 1, S, S) batch."""

    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net(x))


def flush_denormals(net: torch.nn.Module) -> int:
    """Set float32-subnormal weights (|w| < 1.2e-38) to zero in place; returns how many.

    Weight decay drives the weights of unused units towards zero, into the subnormal range.
    They add nothing an output can show (the change is below 1e-37), but CPUs compute with
    subnormals up to ~100x slower: the small CNN trained on partscounter ran 6.5 ms per 33 crops
    in onnxruntime with them and 0.5 ms without, to the same outputs bit for bit.
    """
    tiny = torch.finfo(torch.float32).tiny
    n = 0
    with torch.no_grad():
        for p in net.parameters():
            small = (p.abs() < tiny) & (p != 0)
            n += int(small.sum())
            p[small] = 0.0
    return n


def _first_dataset(data: dict) -> dict:
    """The dataset whose scale the export carries: the run's one, or a mix's first set
    (configs/data/mix.yaml lists first the photos the model will meet)."""
    return next(iter(data["sets"].values())) if "sets" in data else data


def _training_data(data: dict) -> dict:
    """pickplace.json's record of the data trained on; a mix gives each set's crops and name."""
    if "sets" not in data:
        return {"data": data["name"], "crops": data["crops"]}
    sets = data["sets"]
    return {"data": data["name"], "crops": {k: s["crops"] for k, s in sets.items()},
            "sets": {k: s["name"] for k, s in sets.items()}}


def metadata(ck: dict) -> dict:
    """The classifier's keys of pickplace.json (the exporter adds the file's own)."""
    cfg = ck["config"]
    return {
        "classes": ck["classes"],
        "model": {"name": ck["model"], "hidden": ck.get("hidden")},
        "input": {"name": "crops", "shape": [None, 1, ck["input_size"], ck["input_size"]],
                  "range": [0.0, 1.0], "white": 1.0},
        "output": {"name": "probs", "meaning": "sigmoid output per class (the paper's h)"},
        "preprocess": ck["preprocess"],
        # Reject: a crop is class k only when p_k is its largest output and >= thresholds[k]
        # (chosen on the CV predictions for reject.precision); none in a run from before them.
        "thresholds": ck.get("thresholds"),
        "reject": (ck["metrics"].get("reject") or {}).get("cv"),
        "grayscale": "matlab",
        "extractor": cfg["extractor"],
        "workspace": {"px_per_cm": float(_first_dataset(cfg["data"])["px_per_cm"]),
                      "size_cm": None, "corners_px": None},
        "training": {**_training_data(cfg["data"]), "optim": cfg["optim"]["name"],
                     "lam": cfg["lam"], "folds": cfg["folds"]},
        "metrics": {k: ck["metrics"].get(k) for k in
                    ("cv_accuracy_mean", "cv_accuracy_std", "fold_accuracy", "train_seconds")},
    }


def graph(ck: dict) -> Graph:
    net = checkpoint.network(ck)
    flushed = flush_denormals(net)
    size = int(ck["input_size"])
    probe = torch.rand(16, 1, size, size, generator=torch.Generator().manual_seed(0))
    wrapped = Probs(net).eval()

    def files(folder: Path) -> None:
        with warnings.catch_warnings():  # TorchScript is deprecated; users of model.ts remain
            warnings.simplefilter("ignore")
            torch.jit.trace(wrapped, probe).save(str(folder / "model.ts"))
        if ck["model"] == "mlp":  # the paper's weights files: one row per unit
            np.savetxt(folder / "Theta1.txt", net.theta1.detach().double().numpy(), fmt="%.10e")
            np.savetxt(folder / "Theta2.txt", net.theta2.detach().double().numpy(), fmt="%.10e")

    return Graph(net=wrapped, probes=[probe], inputs=["crops"], outputs=["probs"],
                 axes={"crops": {0: "n"}, "probs": {0: "n"}}, tol=PARITY_TOL,
                 meta={**metadata(ck), "denormal_weights_flushed": flushed}, files=files)
