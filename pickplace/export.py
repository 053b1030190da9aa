"""`python -m pickplace.export run=RUN_DIR out=DIR`: a trained run as a deployable folder.

DIR gets `model.onnx` and `pickplace.json` (classes, input, preprocessing or scale, thresholds,
training metrics, source run, git commit, the ONNX file's hash and its parity with torch); a
classifier also `model.ts` and, for the MLP, `Theta1.txt` / `Theta2.txt`. The exporter, for every
task, is `pickplace/training/export.py`; this entry point only runs it and says what it wrote.
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.errors import UserError, require
from pickplace.runtime.bundle import META

require("export", "torch")  # the lean install: one line naming the extra, not a traceback
from pickplace.training.export import export  # noqa: E402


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
