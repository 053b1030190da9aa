"""The one exporter, for every task: a run's model.pt -> an export folder.

A task says what its graph is (`Graph`: the network as the runtime reads it, probe inputs, names,
dynamic axes, its parity tolerance, its keys of pickplace.json and any files of its own); this
module traces it to ONNX, checks onnxruntime against torch on every probe, and writes
`model.onnx` + `pickplace.json` into a folder built beside `out` and swapped in whole, so a
failed export leaves the old folder as it was. `python -m pickplace.export` is its entry point.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from pickplace.atomic import build_dir
from pickplace.runtime.bundle import FORMAT, META
from pickplace.training import checkpoint


@dataclass
class Graph:
    """What a task exports."""

    net: nn.Module  # computes the graph's outputs from its inputs, as the runtime reads them
    probes: list[torch.Tensor]  # the first is traced; every one is checked in onnxruntime
    inputs: list[str]
    outputs: list[str]
    axes: dict[str, dict[int, str]]  # dynamic axes, by input or output name
    tol: float  # the largest |onnxruntime - torch| allowed on any output
    meta: dict[str, Any]  # the task's keys of pickplace.json
    files: Callable[[Path], None] | None = None  # writes the task's own files into the folder


def git_commit() -> str | None:
    """The commit the exporting code is at (pickplace.json's `git_commit`), or None."""
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                           timeout=5, cwd=Path(__file__).resolve().parent)
        return r.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def export(run: Path, out: Path, opset: int = 17) -> Path:
    """Write the export folder for the run folder (or model.pt) `run` to `out`; returns `out`."""
    return export_checkpoint(checkpoint.load(run), Path(run), out, opset)


def export_checkpoint(ck: dict, run: Path, out: Path, opset: int = 17) -> Path:
    """Export a loaded checkpoint (`checkpoint.load`, or a dict of that format)."""
    from pickplace.training import classify_export, detect_export  # the tasks' graphs

    graph = {"classify": classify_export.graph, "detect": detect_export.graph}[ck["task"]](ck)
    out = Path(out).resolve()
    with build_dir(out) as tmp:
        onnx_path = tmp / "model.onnx"
        with warnings.catch_warnings():  # the TorchScript-based exporter is deprecated, not gone
            warnings.simplefilter("ignore")
            torch.onnx.export(graph.net, (graph.probes[0],), str(onnx_path),
                              input_names=graph.inputs, output_names=graph.outputs,
                              dynamic_axes=graph.axes, opset_version=opset, dynamo=False)
        parity = _parity(onnx_path, graph)
        if graph.files is not None:
            graph.files(tmp)
        meta = {"format": FORMAT, **graph.meta, "source_run": str(Path(run).resolve()),
                "git_commit": git_commit(),
                "onnx_sha256": hashlib.sha256(onnx_path.read_bytes()).hexdigest(),
                "parity_max_abs_diff": parity}
        (tmp / META).write_text(json.dumps(meta, indent=1, default=float) + "\n")
    return out


def _parity(onnx_path: Path, graph: Graph) -> float:
    """The largest |onnxruntime - torch| over every probe and output; a RuntimeError past tol."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    parity = 0.0
    with torch.no_grad():
        for x in graph.probes:
            want = graph.net(x)
            want = [want] if isinstance(want, torch.Tensor) else list(want)
            got = sess.run(graph.outputs, {graph.inputs[0]: x.numpy()})
            for g, w in zip(got, want, strict=True):
                parity = max(parity, float(np.abs(g - w.numpy()).max()))
    if parity > graph.tol:
        raise RuntimeError(f"ONNX and torch disagree by {parity:g} (> {graph.tol})")
    return parity
