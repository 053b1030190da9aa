"""heatnet's export (task=detect), for the one exporter (training/export.py).

The graph takes `frame` (1, 3, H, W) RGB in [0, 1] at the net's scale, H and W any multiples of 16,
and gives `heat` (1, K, H/4, W/4, sigmoid) and `reg` (1, 6, H/4, W/4); `runtime/detector.py` scales,
pads and decodes with numpy and onnxruntime only. The outputs are checked against torch on a
frame of another size than the one traced too, so the dynamic axes are proven.
"""

from __future__ import annotations

import torch

from pickplace.models.heatnet import HeatNetOutputs
from pickplace.training import checkpoint
from pickplace.training.export import Graph

PARITY_TOL = 1e-4  # heat and log sizes; float32 convolutions summed in another order


def metadata(ck: dict) -> dict:
    """heatnet's keys of pickplace.json (the exporter adds the file's own)."""
    cfg = ck["config"]
    data = cfg["data"]
    first = next(iter(data["sets"].values())) if "sets" in data else data
    return {
        "task": "detect",
        "classes": ck["classes"],
        "channels": ck.get("channels", ck["classes"]),  # heat channels: the classes (+ OTHER)
        "model": {"name": "heatnet", "channels": cfg["model"]["channels"],
                  "blocks": cfg["model"]["blocks"]},
        "input": {"name": "frame", "shape": [1, 3, None, None], "range": [0.0, 1.0],
                  "colour": "RGB", "multiple": 16, "px_per_cm": float(ck["px_per_cm"])},
        "output": {"heat": "sigmoid centre probability per class at 1/4",
                   "reg": "offset x, y; log w, log h (input px); sin 2a, cos 2a"},
        "thresholds": ck["thresholds"],  # a peak of channel k counts when its heat >= this
        # classify-export keys the runtime reads: a detector has no crops and no extractor
        "preprocess": None,
        "extractor": None,
        "workspace": {"px_per_cm": float(first["px_per_cm"]), "size_cm": None, "corners_px": None},
        "training": {"data": data["name"], "sets": list(data.get("sets", {})) or None,
                     "steps": ck["metrics"]["steps"], "optim": cfg["optim"]["name"]},
        "metrics": {"held_out": ck["metrics"]["held_out"],
                    "train_seconds": ck["metrics"]["train_seconds"]},
    }


def graph(ck: dict) -> Graph:
    probe = torch.rand(1, 3, 192, 256, generator=torch.Generator().manual_seed(0))
    other = torch.rand(1, 3, 368, 640, generator=torch.Generator().manual_seed(1))
    return Graph(net=HeatNetOutputs(checkpoint.network(ck)).eval(), probes=[probe, other],
                 inputs=["frame"], outputs=["heat", "reg"],
                 axes={"frame": {2: "h", 3: "w"}, "heat": {2: "oh", 3: "ow"},
                       "reg": {2: "oh", 3: "ow"}},
                 tol=PARITY_TOL, meta=metadata(ck))
