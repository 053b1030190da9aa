"""The classifier's input: MATLAB-faithful bicubic resizing of a frame's crops, against a plain
implementation and OpenCV.

    .venv/bin/python benchmarks/preprocess.py [--frames 12] [--repeats 7]
        [--out experiments/results/preprocess_speed.md]

The crops are the robust extractor's blobs on real 1280x720 frames (and synthetic ones), cut
from the frame and resized to Model 1's 20x20, one core, as the deployed path does them. Rows:
- ours: `vision.preprocess.imresize_bicubic` (imresize.m's weights, both passes, uint8 rounding
  between them);
- the plain implementation: the same weights applied tap by tap in a Python loop, the form
  MATLAB's mex sums in (ours must equal it bit for bit, and the script stops if it does not);
- OpenCV's `cv2.resize(INTER_CUBIC)`: the speed a resize can have, not MATLAB's numbers (its
  kernel is a = -0.75 and it does not widen the kernel when shrinking).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from extract import frames  # noqa: E402  (the frames of the extraction benchmark)
from results import table, write  # noqa: E402

from pickplace.vision.extractors import make_extractor  # noqa: E402
from pickplace.vision.grayscale import rgb2gray  # noqa: E402
from pickplace.vision.preprocess import contributions, imresize_bicubic  # noqa: E402

SIZE = 20  # Model 1's input side


def plain(img: np.ndarray, out_shape: tuple[int, int]) -> np.ndarray:
    """imresize.m bicubic on uint8, one tap at a time: the baseline and the reference."""
    rows, cols = out_shape
    out = img.astype(np.float64)
    scales = (rows / img.shape[0], cols / img.shape[1])
    for dim in np.argsort(scales, kind="stable"):
        w, ind = contributions(out.shape[dim], (rows, cols)[dim], scales[dim])
        src = out if dim == 0 else out.T
        acc = np.zeros((w.shape[0], src.shape[1]))
        for k in range(w.shape[1]):
            acc += w[:, k, None] * src[ind[:, k]]
        out = np.clip(np.floor((acc if dim == 0 else acc.T) + 0.5), 0, 255)
    return out.astype(np.uint8)


def opencv(img: np.ndarray, out_shape: tuple[int, int]) -> np.ndarray:
    return cv2.resize(img, (out_shape[1], out_shape[0]), interpolation=cv2.INTER_CUBIC)


def crops_of(bgr: np.ndarray) -> list[np.ndarray]:
    """The gray crops the deployed path resizes for one frame (robust extractor, 40 px/cm)."""
    blobs = make_extractor({"name": "robust"}, 40.0)(bgr)
    return [rgb2gray(bgr[y:y + h, x:x + w]) for x, y, w, h in (b.bbox for b in blobs)]


def per_frame_ms(fn, crop_sets: list[list[np.ndarray]], repeats: int) -> float:
    """Median over frames of the per-frame median over repeats: all of a frame's crops, in ms."""
    per = []
    for crops in crop_sets:
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for c in crops:
                fn(c, (SIZE, SIZE))
            ts.append(1000 * (time.perf_counter() - t0))
        per.append(statistics.median(ts))
    return statistics.median(per)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=12, help="frames per source")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", type=Path,
                    default=ROOT / "experiments" / "results" / "preprocess_speed.md")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    rows = []
    for kind in ("real", "synthetic"):
        sets = [crops_of(f) for k, f in frames(args.frames) if k == kind]
        if not sets:
            continue
        for c in (c for s in sets for c in s):  # the reference holds, or nothing is printed
            if not np.array_equal(imresize_bicubic(c, (SIZE, SIZE)), plain(c, (SIZE, SIZE))):
                sys.exit(f"preprocess benchmark: ours differs from the tap loop on {c.shape}")
        n = statistics.median(len(s) for s in sets)
        ms = {name: per_frame_ms(fn, sets, args.repeats)
              for name, fn in (("ours", imresize_bicubic), ("plain", plain), ("opencv", opencv))}
        print(f"{kind}: {n:.0f} crops a frame -> {SIZE}x{SIZE}, one core: ours {ms['ours']:.2f} "
              f"ms, plain tap loop {ms['plain']:.2f} ms, cv2.resize {ms['opencv']:.2f} ms")
        ratio = {k: v / ms["ours"] for k, v in ms.items()}
        rows.append(f"| {kind} 1280x720 frames ({len(sets)}), {n:.0f} crops a frame | "
                    f"{ms['ours']:.2f} ms | {ms['plain']:.2f} ms ({ratio['plain']:.1f}x ours) | "
                    f"{ms['opencv']:.2f} ms ({ratio['opencv']:.2f}x ours) |")
    write(args.out, table(
        f"`.venv/bin/python benchmarks/preprocess.py` (a frame's crops to {SIZE}x{SIZE}, one "
        "core, medians over frames of the median of repeats; ours equals the tap loop bit for "
        "bit on every crop):", ["crops", "ours: imresize.m bicubic", "plain tap loop (the same "
        "numbers)", "cv2.resize INTER_CUBIC (not MATLAB's)"], rows))


if __name__ == "__main__":
    main()
