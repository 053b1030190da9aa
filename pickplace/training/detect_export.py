"""A task=detect run as an export folder: heatnet's ONNX graph and its pickplace.json.

The graph takes `frame` (1, 3, H, W) RGB in [0, 1] at the net's scale, H and W any multiples of 16,
and gives `heat` (1, K, H/4, W/4, sigmoid) and `reg` (1, 6, H/4, W/4); `runtime/detector.py` scales,
pads and decodes with numpy and onnxruntime only. The outputs are checked against torch on a
frame of another size than the one traced, so the dynamic axes are proven too.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import numpy as np
import torch

from pickplace.atomic import build_dir
from pickplace.models.heatnet import HeatNet, HeatNetOutputs
from pickplace.runtime.bundle import FORMAT, META

PARITY_TOL = 1e-4  # heat and log sizes; float32 convolutions summed in another order


def build_heatnet(ck: dict) -> HeatNet:
    m = ck["config"]["model"]
    net = HeatNet(len(ck.get("channels", ck["classes"])), tuple(m["channels"]), int(m["blocks"]))
    net.load_state_dict(ck["state_dict"])
    return net.eval().float()


def metadata(ck: dict, run: Path, onnx_path: Path, parity: float, commit: str | None) -> dict:
    cfg = ck["config"]
    data = cfg["data"]
    first = next(iter(data["sets"].values())) if "sets" in data else data
    return {
        "format": FORMAT,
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
        "source_run": str(Path(run).resolve()),
        "git_commit": commit,
        "onnx_sha256": hashlib.sha256(onnx_path.read_bytes()).hexdigest(),
        "parity_max_abs_diff": parity,
    }


def export_detector(ck: dict, run: Path, out: Path, opset: int, commit: str | None) -> Path:
    net = HeatNetOutputs(build_heatnet(ck)).eval()
    probe = torch.rand(1, 3, 192, 256, generator=torch.Generator().manual_seed(0))
    other = torch.rand(1, 3, 368, 640, generator=torch.Generator().manual_seed(1))
    out = Path(out).resolve()
    with build_dir(out) as tmp:
        onnx_path = tmp / "model.onnx"
        with warnings.catch_warnings():  # the TorchScript-based exporter is deprecated, not gone
            warnings.simplefilter("ignore")
            torch.onnx.export(net, (probe,), str(onnx_path), input_names=["frame"],
                              output_names=["heat", "reg"],
                              dynamic_axes={"frame": {2: "h", 3: "w"}, "heat": {2: "oh", 3: "ow"},
                                            "reg": {2: "oh", 3: "ow"}},
                              opset_version=opset, dynamo=False)
        import onnxruntime as ort

        sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
        parity = 0.0
        with torch.no_grad():
            for x in (probe, other):
                got = sess.run(["heat", "reg"], {"frame": x.numpy()})
                want = [t.numpy() for t in net(x)]
                parity = max(parity, *(float(np.abs(g - w).max()) for g, w in zip(got, want,
                                                                                   strict=True)))
        if parity > PARITY_TOL:
            raise RuntimeError(f"ONNX and torch disagree by {parity:g} (> {PARITY_TOL})")
        meta = metadata(ck, run, onnx_path, parity, commit)
        (tmp / META).write_text(json.dumps(meta, indent=1, default=float) + "\n")
    return out
