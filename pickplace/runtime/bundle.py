"""An export folder (model.onnx + pickplace.json), loaded and checked against itself.

The metadata must describe the graph it sits beside: the ONNX file's hash, its input size and its
number of outputs are checked, so a model can never be fed crops it was not trained on.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = 1
META = "pickplace.json"
ONNX = "model.onnx"


class BundleError(ValueError):
    """The export folder is missing, corrupt or inconsistent; the message names the file."""


@dataclass
class Bundle:
    root: Path
    meta: dict[str, Any]
    session: Any  # onnxruntime.InferenceSession

    @property
    def classes(self) -> list[str]:
        return list(self.meta["classes"])

    @property
    def task(self) -> str:
        """classify (crops -> class outputs) or detect (a frame -> heatmaps)."""
        return str(self.meta.get("task", "classify"))

    @property
    def size(self) -> int:
        return int(self.meta["preprocess"]["size"])

    def probs(self, crops: np.ndarray) -> np.ndarray:
        """(N, S, S) float32 crops in [0, 1] -> (N, K) class probabilities."""
        if len(crops) == 0:
            return np.zeros((0, len(self.classes)), np.float32)
        x = np.ascontiguousarray(crops, np.float32).reshape(-1, 1, self.size, self.size)
        return self.session.run(["probs"], {"crops": x})[0]


def load_bundle(root: str | Path, threads: int = 1) -> Bundle:
    """Open an export folder; BundleError names the culprit when anything disagrees."""
    import onnxruntime as ort

    root = Path(root)
    meta_p, onnx_p = root / META, root / ONNX
    for p in (meta_p, onnx_p):
        if not p.is_file():
            raise BundleError(f"{p}: missing (weights= must be an export folder)")
    try:
        meta = json.loads(meta_p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise BundleError(f"{meta_p}: not valid JSON ({e})") from None
    for key in ("format", "classes", "preprocess", "extractor", "workspace", "onnx_sha256"):
        # (a detector's preprocess and extractor are null: it cuts no crops)
        if key not in meta:
            raise BundleError(f"{meta_p}: no '{key}' entry")
    if meta["format"] != FORMAT:
        raise BundleError(f"{meta_p}: format {meta['format']}, this pickplace reads {FORMAT}")
    blob = onnx_p.read_bytes()
    if hashlib.sha256(blob).hexdigest() != meta["onnx_sha256"]:
        raise BundleError(f"{meta_p}: describes another model.onnx (hash mismatch)")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    try:
        sess = ort.InferenceSession(blob, opts, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own types for a bad graph
        raise BundleError(f"{onnx_p}: cannot load ({str(e).splitlines()[0][:120]})") from None
    if meta.get("task") == "detect":
        return _detector(root, meta, meta_p, sess)
    (inp,), (out,) = sess.get_inputs(), sess.get_outputs()
    s = int(meta["preprocess"]["size"])
    if list(inp.shape[1:]) != [1, s, s]:
        raise BundleError(f"{meta_p}: input size {s} but model.onnx takes {inp.shape}")
    if out.shape[-1] != len(meta["classes"]):
        raise BundleError(
            f"{meta_p}: {len(meta['classes'])} classes but model.onnx outputs {out.shape[-1]}"
        )
    return Bundle(root, meta, sess)


def _detector(root: Path, meta: dict, meta_p: Path, sess) -> Bundle:
    """A task=detect export: input `frame` (1, 3, H, W), outputs `heat` (K channels) and `reg`."""
    ins, outs = sess.get_inputs(), sess.get_outputs()
    names = [o.name for o in outs]
    if [i.name for i in ins] != ["frame"] or names != ["heat", "reg"]:
        raise BundleError(f"{meta_p}: task detect, but model.onnx maps "
                          f"{[i.name for i in ins]} -> {names}, not frame -> heat, reg")
    k, classes = outs[0].shape[1], list(meta["classes"])
    chans = list(meta.get("channels", classes))  # the heat channels: the classes, then OTHER
    if chans not in (classes, [*classes, "OTHER"]) or k != len(chans):
        what = f"{len(classes)} classes" + (" and OTHER" if chans == [*classes, "OTHER"] else "")
        raise BundleError(f"{meta_p}: {what} but model.onnx's heat has {k} channels" if k not in (
            len(classes), len(classes) + 1) or chans in (classes, [*classes, "OTHER"]) else
            f"{meta_p}: channels {chans} are not the classes {classes} (then OTHER)")
    for key in ("input", "thresholds"):
        if not isinstance(meta.get(key), dict):
            raise BundleError(f"{meta_p}: task detect needs an '{key}' entry")
    ppcm = meta["input"].get("px_per_cm")
    if not isinstance(ppcm, int | float) or not ppcm > 0:
        raise BundleError(f"{meta_p}: input.px_per_cm={ppcm!r}: the net's scale, must be > 0")
    if outs[1].shape[1] != 6:
        raise BundleError(f"{meta_p}: model.onnx's reg has {outs[1].shape[1]} channels, not 6")
    missing = [c for c in chans if c not in meta["thresholds"]]
    if missing:
        raise BundleError(f"{meta_p}: thresholds name no {missing[0]!r}")
    return Bundle(root, meta, sess)
