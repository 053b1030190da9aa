"""`pickplace MODE key=value ...`: one command for every stage, as Ultralytics' `yolo MODE ...`.

`pickplace train model=mlp hidden=25` is `python -m pickplace.train model=mlp hidden=25`; the
mode only picks the module, every argument after it goes to that module's Hydra entry point
unchanged (so `--help`, `-m` sweeps and `hydra.run.dir=` work as they do there). The modes that
need the training extra say so in one line on the lean install instead of a torch traceback.
"""

from __future__ import annotations

import runpy
import sys

from pickplace.errors import missing_extra

# mode -> (module, what it does); the order is the flow's.
MODES = {
    "synth": ("pickplace.data.synth", "make a synthetic workspace (configs/synth.yaml)"),
    "preview": ("pickplace.data.preview", "montage and annotated scene of a workspace"),
    "gap": ("pickplace.data.gap", "synthetic crops and sizes beside real photos"),
    "bake": ("pickplace.data.bake", "a dataset with its audit applied, as plain YOLO files"),
    "extract": ("pickplace.extract", "objects and centres in cm from frames (no model)"),
    "train": ("pickplace.train", "train a classifier (task=classify) or heatnet (task=detect)"),
    "export": ("pickplace.export", "a run to an export folder: model.onnx + pickplace.json"),
    "predict": ("pickplace.predict", "detections of an export on frames, as JSONL"),
    "evaluate": ("pickplace.evaluate", "predictions against labels, per class"),
    "calibrate": ("pickplace.calibrate", "workspace calibration from markers or points"),
    "deploy": ("pickplace.deploy", "drive an arm (or the simulated one) from a camera"),
    "studio": ("pickplace.studio", "label, review, capture and run the cell in the browser"),
    "demo": ("pickplace.demo", "the whole flow on the built-in data, end to end"),
}


def usage() -> str:
    rows = "\n".join(f"  {m:<10} {what}" for m, (_, what) in MODES.items())
    return (f"usage: pickplace MODE [key=value ...]\n\nmodes:\n{rows}\n\n"
            "`pickplace MODE --help` shows a mode's settings.")


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help", "help"):
        print(usage())
        raise SystemExit(0 if args else 2)
    mode, rest = args[0], args[1:]
    if mode not in MODES:
        print(f"pickplace: error: unknown mode {mode!r} (one of: {', '.join(MODES)})",
              file=sys.stderr)
        raise SystemExit(2)
    module = MODES[mode][0]
    sys.argv = [f"pickplace {mode}", *rest]
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except ModuleNotFoundError as e:  # at import: a mode whose module needs an extra
        line = missing_extra(e)
        if line is None:
            raise
        print(f"pickplace {mode}: error: {line}", file=sys.stderr)
        raise SystemExit(2) from None

if __name__ == "__main__":
    main()
