"""`python -m pickplace.export run=RUN_DIR out=DIR`: a trained run as a deployable folder.

DIR gets `model.onnx` (crops N x 1 x S x S in [0, 1] -> class probabilities N x K, the paper's
sigmoid outputs), `pickplace.json` (classes, input size, preprocessing, extractor and workspace
settings, training metrics, source run, git commit, the ONNX file's hash), `model.ts`
(TorchScript) and, for the MLP, the paper-style weight files `Theta1.txt` / `Theta2.txt`. The folder
is written beside DIR and swapped in whole; the ONNX outputs are checked against torch first.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import warnings
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig

from pickplace.atomic import build_dir
from pickplace.cli import hydra_main
from pickplace.errors import UserError
from pickplace.models import MLP, SmallCNN
from pickplace.runtime.bundle import FORMAT, META

PARITY_TOL = 1e-5


class _Probs(torch.nn.Module):
    """What the deployed graph computes: h = sigmoid(logits) of a (N, 1, S, S) batch."""

    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net(x))


def load_checkpoint(run: Path) -> dict:
    path = Path(run) / "model.pt"
    if not path.is_file():
        raise UserError(f"run={run}: no model.pt (train with final_model=true)")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # a truncated or foreign file: say which, not how pickle failed
        raise UserError(f"{path}: not a pickplace checkpoint ({type(e).__name__})") from None
    if not isinstance(ck, dict) or "state_dict" not in ck or "classes" not in ck:
        raise UserError(f"{path}: not a pickplace checkpoint (no state_dict/classes)")
    return ck


def build_model(ck: dict) -> torch.nn.Module:
    sd, k, size = ck["state_dict"], len(ck["classes"]), int(ck["input_size"])
    if ck["model"] == "mlp":
        net = MLP(size * size, int(ck["hidden"]), k)
    elif ck["model"] == "cnn":
        net = SmallCNN(k, tuple(ck["config"]["model"]["channels"]), size)
    else:
        raise UserError(f"checkpoint model {ck['model']!r} is unknown")
    net.load_state_dict(sd)
    return net.eval().float()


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


def _git_commit() -> str | None:
    try:
        r = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        )
        return r.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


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


def metadata(ck: dict, run: Path, onnx_path: Path, parity: float) -> dict:
    cfg = ck["config"]
    return {
        "format": FORMAT,
        "classes": ck["classes"],
        "model": {"name": ck["model"], "hidden": ck.get("hidden")},
        "input": {
            "name": "crops",
            "shape": [None, 1, ck["input_size"], ck["input_size"]],
            "range": [0.0, 1.0],
            "white": 1.0,
        },
        "output": {"name": "probs", "meaning": "sigmoid output per class (the paper's h)"},
        "preprocess": ck["preprocess"],
        # Reject: a crop is class k only when p_k is its largest output and >= thresholds[k]
        # (chosen on the CV predictions for reject.precision); none in a run from before them.
        "thresholds": ck.get("thresholds"),
        "reject": (ck["metrics"].get("reject") or {}).get("cv"),
        "grayscale": "matlab",
        "extractor": cfg["extractor"],
        "workspace": {
            "px_per_cm": float(_first_dataset(cfg["data"])["px_per_cm"]),
            "size_cm": None,
            "corners_px": None,
        },
        "training": {
            **_training_data(cfg["data"]),
            "optim": cfg["optim"]["name"],
            "lam": cfg["lam"],
            "folds": cfg["folds"],
        },
        "metrics": {
            k: ck["metrics"].get(k)
            for k in ("cv_accuracy_mean", "cv_accuracy_std", "fold_accuracy", "train_seconds")
        },
        "source_run": str(Path(run).resolve()),
        "git_commit": _git_commit(),
        "onnx_sha256": hashlib.sha256(onnx_path.read_bytes()).hexdigest(),
        "parity_max_abs_diff": parity,
    }


def export(run: Path, out: Path, opset: int = 17) -> Path:
    """Write the export folder for `run` to `out`; returns `out`."""
    ck = load_checkpoint(run)
    if ck.get("task") == "detect":  # heatnet: a whole-frame graph, its own metadata
        from pickplace.training.detect_export import export_detector

        return export_detector(ck, run, out, opset, _git_commit())
    net = build_model(ck)
    flushed = flush_denormals(net)
    size = int(ck["input_size"])
    probe = torch.rand(16, 1, size, size, generator=torch.Generator().manual_seed(0))
    out = Path(out).resolve()
    with build_dir(out) as tmp:
        wrapped = _Probs(net).eval()
        onnx_path = tmp / "model.onnx"
        with warnings.catch_warnings():  # the TorchScript-based exporter is deprecated, not gone
            warnings.simplefilter("ignore")
            torch.onnx.export(
                wrapped,
                (probe,),
                str(onnx_path),
                input_names=["crops"],
                output_names=["probs"],
                dynamic_axes={"crops": {0: "n"}, "probs": {0: "n"}},
                opset_version=opset,
                dynamo=False,
            )
            ts = torch.jit.trace(wrapped, probe)
        ts.save(str(tmp / "model.ts"))
        import onnxruntime as ort

        sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
        got = sess.run(["probs"], {"crops": probe.numpy()})[0]
        with torch.no_grad():
            want = wrapped(probe).numpy()
        parity = float(np.abs(got - want).max())
        if parity > PARITY_TOL:
            raise RuntimeError(f"ONNX and torch disagree by {parity:g} (> {PARITY_TOL})")
        if ck["model"] == "mlp":
            # The paper's weights file: ex4 layout, bias column first, one row per unit.
            np.savetxt(tmp / "Theta1.txt", net.theta1.detach().double().numpy(), fmt="%.10e")
            np.savetxt(tmp / "Theta2.txt", net.theta2.detach().double().numpy(), fmt="%.10e")
        meta = metadata(ck, run, onnx_path, parity)
        meta["denormal_weights_flushed"] = flushed
        (tmp / META).write_text(json.dumps(meta, indent=1) + "\n")
    return out


def run(cfg: DictConfig) -> None:
    if cfg.run is None:
        raise UserError("run=RUN_DIR (a training run folder with model.pt) is required")
    out = export(Path(cfg.run), Path(cfg.out), int(cfg.opset))
    meta = json.loads((out / META).read_text())
    if meta.get("task") == "detect":
        thr = ", ".join(f"{c} {v:.2f}" for c, v in meta["thresholds"].items())
        print(f"export: {cfg.run} -> {out} (model.onnx, {META}); heatnet at "
              f"{meta['input']['px_per_cm']:g} px/cm, classes {meta['classes']}, peak thresholds "
              f"{thr}, ONNX parity {meta['parity_max_abs_diff']:.1e}")
        return
    acc = meta["metrics"]["cv_accuracy_mean"]
    thr = meta.get("thresholds") or {}
    rej = ", reject below " + ", ".join(f"{c} {v:.3f}" for c, v in thr.items()) if thr else ""
    print(
        f"export: {cfg.run} -> {out} (model.onnx, {META}, model.ts"
        f"{', Theta1.txt, Theta2.txt' if meta['model']['name'] == 'mlp' else ''}); "
        f"{meta['model']['name']} on {meta['preprocess']['method']} crops, classes "
        f"{meta['classes']}, cv {100 * acc:.2f} %{rej}, ONNX parity "
        f"{meta['parity_max_abs_diff']:.1e}"
    )


def main() -> None:
    hydra_main("export", run, "export")


if __name__ == "__main__":
    main()
