"""The deployed path's start-up and per-frame time (targets: first frame within 1.5 s, <= 15 ms
per 1280x720 frame on one core), beside the same pipeline classifying with torch.

    .venv/bin/python benchmarks/predict.py [--weights checkpoints/demo] [--frames 12] [--starts 5]
        [--out experiments/results/predict_<export folder's name>.md]

Start-up: wall time from spawning a fresh Python to its first frame's detections, for our
onnxruntime predictor and for one that loads model.pt with torch. Per frame: extraction +
crops + classification on 1280x720 frames (real partscounter frames when present, and synthetic
scenes resized), decoding excluded, one thread everywhere.

A heatnet export (task=detect) as --weights: the learned detector (DetectPredictor: scale, pad,
onnxruntime, heatmap decoding; target <= 20 ms per 1280x720 frame on one core) beside the same net
in torch (built from the export's source run, model.pt) behind the same scaling and heatmap
decoding, both timed at start-up and per frame (image decoding excluded, one thread).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from extract import frames  # noqa: E402  (the same frames as the extraction benchmark)


def first_frame_script(module: str, cls: str) -> str:
    """A child process that loads an export with the deployed path's `module.cls` (no torch)
    and runs one frame: the time to its first detections is a start-up."""
    return f"""
import sys, cv2
cv2.setNumThreads(1)
from pickplace.runtime.bundle import load_bundle
from pickplace.runtime.{module} import {cls}
from pickplace.vision.image import read_image
p = {cls}(load_bundle(sys.argv[1]))
d = p.frame(read_image(sys.argv[2]))
print("FIRST", len(d), flush=True)
"""


OURS = first_frame_script("predictor", "Predictor")

TORCH = """
import sys, json, cv2, torch
cv2.setNumThreads(1); torch.set_num_threads(1)
from pickplace.training.checkpoint import load, network
from pickplace.vision.extractors import make_extractor
from pickplace.vision.grayscale import rgb2gray
from pickplace.vision.image import read_image
from pickplace.vision.preprocess import preprocess
meta = json.load(open(sys.argv[1] + "/pickplace.json"))
net = network(load(meta["source_run"]))
ex = make_extractor(meta["extractor"], meta["workspace"]["px_per_cm"])
img = read_image(sys.argv[2]); g = rgb2gray(img)
import numpy as np
crops = np.array([preprocess(g[y:y+h, x:x+w], meta["preprocess"]["method"], 20) for x, y, w, h in
         (b.bbox for b in ex(img))])
with torch.no_grad():
    out = torch.sigmoid(net(torch.tensor(crops)[:, None].float()))
print("FIRST", len(out), flush=True)
"""

OURS_DETECT = first_frame_script("detector", "DetectPredictor")

TORCH_DETECT = """
import sys, cv2, torch
cv2.setNumThreads(1); torch.set_num_threads(1)
sys.path.insert(0, "benchmarks")
from predict import torch_detector
from pickplace.vision.image import read_image
d = torch_detector(sys.argv[1]).frame(read_image(sys.argv[2]))
print("FIRST", len(d), flush=True)
"""


def torch_detector(weights: str):
    """The export's heatnet in torch, from its source run's model.pt, behind DetectPredictor's
    own scaling, padding and decoding: only the net's runtime differs from ours."""
    import torch

    from pickplace.models.heatnet import HeatNetOutputs
    from pickplace.runtime.detector import DetectPredictor
    from pickplace.training.checkpoint import load, network

    meta = json.loads((Path(weights) / "pickplace.json").read_text())
    net = HeatNetOutputs(network(load(Path(meta["source_run"])))).eval()

    class Session:  # the one onnxruntime call DetectPredictor makes, answered by torch
        def run(self, names, feeds):
            with torch.no_grad():
                heat, reg = net(torch.from_numpy(feeds["frame"]))
            return [{"heat": heat, "reg": reg}[n].numpy() for n in names]

    return DetectPredictor(SimpleNamespace(meta=meta, session=Session()))


def first_frame_seconds(code: str, weights: str, image: str) -> float:
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-c", code, weights, image], stdout=subprocess.PIPE,
                         text=True, cwd=ROOT)
    for line in p.stdout:
        if line.startswith("FIRST"):
            dt = time.perf_counter() - t0
            p.wait()
            return dt
    raise SystemExit(f"predict benchmark: the child failed (exit {p.wait()})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", default=str(ROOT / "checkpoints" / "demo"))
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--starts", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=None,
                    help="the markdown table (default experiments/results/predict_NAME.md, NAME "
                         "the export folder's name)")
    args = ap.parse_args()
    args.out = args.out or ROOT / "experiments" / "results" / \
        f"predict_{Path(args.weights).resolve().name}.md"
    if not (Path(args.weights) / "pickplace.json").is_file():
        raise SystemExit(f"predict benchmark: no export at {args.weights} (run `make demo`)")
    cv2.setNumThreads(1)
    fr = frames(args.frames)
    meta = json.loads((Path(args.weights) / "pickplace.json").read_text())
    if meta.get("task") == "detect":
        return detector(args, fr)
    with tempfile.TemporaryDirectory() as d:
        img = str(Path(d) / "frame.png")
        cv2.imwrite(img, fr[0][1])
        ours = [first_frame_seconds(OURS, args.weights, img) for _ in range(args.starts)]
        torch_ = [first_frame_seconds(TORCH, args.weights, img) for _ in range(args.starts)]
    print(f"start-up to the first frame's detections (median of {args.starts} fresh processes):")
    t_ours = statistics.median(ours)
    print(f"  ours: onnxruntime + numpy + OpenCV   {t_ours:6.2f} s   (target 1.5 s)")
    print(f"  same pipeline, torch classifier      {statistics.median(torch_):6.2f} s")
    rows = [f"| start-up to the first frame's detections (median of {args.starts} fresh "
            f"processes) | {t_ours:.2f} s | {statistics.median(torch_):.2f} s |"]

    from pickplace.runtime.bundle import load_bundle
    from pickplace.runtime.predictor import Predictor

    pred = Predictor(load_bundle(args.weights, threads=1))
    for kind in sorted({k for k, _ in fr}):
        imgs = [im for k, im in fr if k == kind]
        per, n_det = [], []
        for im in imgs:
            ts = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                dets = pred.frame(im)
                ts.append(time.perf_counter() - t0)
            per.append(statistics.median(ts))
            n_det.append(len(dets))
        print(f"{kind} frames: {len(imgs)} x 1280x720, one core: median "
              f"{1000 * statistics.median(per):.1f} ms/frame (extract + classify, "
              f"{np.median(n_det):.0f} objects/frame; target 15 ms)")
        rows.append(f"| a {kind} 1280x720 frame, one core: extract + classify "
                    f"({np.median(n_det):.0f} objects/frame) | "
                    f"{1000 * statistics.median(per):.1f} ms | |")
    write_table(args, rows, "same pipeline, torch classifier")


def write_table(args, rows: list[str], baseline: str) -> None:
    """The run's figures as the markdown table the docs include (written whole)."""
    from results import invocation, shown, table, write

    write(args.out, table(f"`{invocation('predict.py', args.weights)}` (one thread, image "
                          "decoding excluded, medians):",
                          [str(shown(args.weights)), "ours: onnxruntime + numpy + OpenCV",
                           baseline], rows))


def per_frame_ms(fn, imgs: list[np.ndarray], repeats: int) -> tuple[float, float]:
    """(median over frames of each frame's median ms over repeats, median detections)."""
    per, n_det = [], []
    for im in imgs:
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            dets = fn(im)
            ts.append(time.perf_counter() - t0)
        per.append(statistics.median(ts))
        n_det.append(len(dets))
    return 1000 * statistics.median(per), float(np.median(n_det))


def detector(args, fr: list[tuple[str, np.ndarray]]) -> None:
    """A heatnet export: ours (onnxruntime) against the same net in torch, one thread each."""
    with tempfile.TemporaryDirectory() as d:
        img = str(Path(d) / "frame.png")
        cv2.imwrite(img, fr[0][1])
        ours = [first_frame_seconds(OURS_DETECT, args.weights, img) for _ in range(args.starts)]
        torch_ = [first_frame_seconds(TORCH_DETECT, args.weights, img) for _ in range(args.starts)]
    print(f"heatnet start-up to the first frame's detections (median of {args.starts} fresh "
          "processes):")
    print(f"  ours: onnxruntime + numpy + OpenCV   {statistics.median(ours):6.2f} s   "
          "(target 1.5 s)")
    print(f"  same net in torch                    {statistics.median(torch_):6.2f} s")
    rows = [f"| start-up to the first frame's detections (median of {args.starts} fresh "
            f"processes) | {statistics.median(ours):.2f} s | {statistics.median(torch_):.2f} s |"]

    import torch

    from pickplace.runtime.bundle import load_bundle
    from pickplace.runtime.detector import DetectPredictor

    torch.set_num_threads(1)
    ours_p = DetectPredictor(load_bundle(args.weights, threads=1))
    torch_p = torch_detector(args.weights)
    # A first inference allocates; it also checks the baseline is the same net (same detections).
    a, b = (p.frame(fr[0][1]) for p in (ours_p, torch_p))
    if [d["label"] for d in a] != [d["label"] for d in b]:
        print("note: the torch net's detections differ from ours on the first frame")
    for kind in sorted({k for k, _ in fr}):
        imgs = [im for k, im in fr if k == kind]
        ms, n = per_frame_ms(ours_p.frame, imgs, args.repeats)
        ms_t, _ = per_frame_ms(torch_p.frame, imgs, args.repeats)
        print(f"{kind} frames: {len(imgs)} x 1280x720, one core: median {ms:.1f} ms/frame "
              f"(scale + heatnet + decode, {n:.0f} detections/frame; target 20 ms); same net "
              f"in torch {ms_t:.1f} ms/frame")
        rows.append(f"| a {kind} 1280x720 frame, one core: scale + heatnet + decode "
                    f"({n:.0f} detections/frame) | {ms:.1f} ms | {ms_t:.1f} ms |")
    write_table(args, rows, "same net in torch")


if __name__ == "__main__":
    main()
