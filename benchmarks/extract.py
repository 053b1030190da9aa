"""Extraction speed on 1280x720 frames, one core, decoding excluded: ours against two baselines.

    .venv/bin/python benchmarks/extract.py [--frames 12] [--repeats 5]
        [--out experiments/results/extract_speed.md]

Runs, on the same frames (real partscounter frames when ../shared/data/partscounter is present,
and synthetic scenes resized to 1280x720): our `robust` (fast Canny), our `paper` with the fast and
with the faithful MATLAB Canny, a plain OpenCV version of the paper's pipeline (cvtColor, Otsu,
blur + cv2.Canny, dilate, flood-fill, connected components) and a scikit-image implementation of the
same pipeline. Prints median ms/frame and each one's ratio to the plain OpenCV baseline, and
writes them as the markdown table docs/extraction.md includes.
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
PARTSCOUNTER = ROOT.parent / "shared" / "data" / "partscounter" / "images" / "train"
SYNTH = ROOT / "data" / "synthetic" / "images" / "scenes"


def plain_opencv(bgr: np.ndarray) -> list[tuple[int, int, int, int]]:
    """The paper's section III as one would first write it with OpenCV."""
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    _, bw = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    edges = cv2.Canny(cv2.GaussianBlur(bw, (0, 0), 1.41), 50, 125)
    dil = cv2.dilate(edges, cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3)))
    flood = dil.copy()
    mask = np.zeros((dil.shape[0] + 2, dil.shape[1] + 2), np.uint8)
    cv2.floodFill(flood, mask, (0, 0), 255)
    filled = dil | cv2.bitwise_not(flood)
    n, _, stats, _ = cv2.connectedComponentsWithStats(filled, connectivity=8)
    return [tuple(int(v) for v in stats[i, :4]) for i in range(1, n)]


def scikit_image(bgr: np.ndarray) -> list[tuple[int, int, int, int]]:
    """The same pipeline with scikit-image and scipy.ndimage."""
    from scipy import ndimage as ndi
    from skimage import color, feature, filters, measure, morphology

    gray = color.rgb2gray(bgr[..., ::-1])
    bw = gray > filters.threshold_otsu(gray)
    edges = feature.canny(bw.astype(float), sigma=1.41)
    dil = morphology.dilation(edges, morphology.footprint_rectangle((3, 3)))
    filled = ndi.binary_fill_holes(dil)
    lab = measure.label(filled, connectivity=2)
    return [(r.bbox[1], r.bbox[0], r.bbox[3] - r.bbox[1], r.bbox[2] - r.bbox[0])
            for r in measure.regionprops(lab)]


def frames(n: int) -> list[tuple[str, np.ndarray]]:
    out = []
    if PARTSCOUNTER.is_dir():
        files = sorted(PARTSCOUNTER.glob("*.jpg"))
        for p in files[:: max(len(files) // n, 1)][:n]:
            out.append(("real", cv2.imread(str(p))))
    else:
        print(f"note: {PARTSCOUNTER} absent; real frames skipped", file=sys.stderr)
    if SYNTH.is_dir():
        for p in sorted(SYNTH.glob("*.jpg"))[:n]:
            out.append(("synthetic", cv2.resize(cv2.imread(str(p)), (1280, 720))))
    else:
        print(f"note: {SYNTH} absent (run `make data`); synthetic frames skipped", file=sys.stderr)
    if not out:
        raise SystemExit("extract benchmark: no frames to time")
    return out


def time_ms(fn, imgs: list[np.ndarray], repeats: int) -> float:
    """Median over frames of the per-frame median over repeats, in ms."""
    fn(imgs[0])  # warm-up: imports, allocations
    per = []
    for img in imgs:
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn(img)
            ts.append(time.perf_counter() - t0)
        per.append(statistics.median(ts))
    return 1000 * statistics.median(per)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=12, help="frames per source")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=ROOT / "experiments" / "results" /
                    "extract_speed.md", help="the markdown table (written whole)")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    from results import table, write

    from pickplace.vision.extractors import make_extractor

    methods = {
        "plain OpenCV paper pipeline (baseline)": plain_opencv,
        "scikit-image paper pipeline": scikit_image,
        "ours: robust (fast Canny)": make_extractor({"name": "robust"}),
        "ours: paper, fast Canny": make_extractor({"name": "paper", "canny": "fast"}),
        "ours: paper, faithful MATLAB Canny": make_extractor({"name": "paper", "canny": "matlab"}),
    }
    fr = frames(args.frames)
    kinds = sorted({k for k, _ in fr})
    cells: dict[str, list[str]] = {name: [] for name in methods}
    for kind in kinds:
        imgs = [im for k, im in fr if k == kind]
        print(f"\n{kind} frames: {len(imgs)} x 1280x720, one core, median ms/frame")
        base = None
        for name, fn in methods.items():
            ms = time_ms(fn, imgs, args.repeats)
            base = base or ms
            print(f"  {name:40s} {ms:8.2f} ms   {ms / base:5.2f}x baseline")
            cells[name].append(f"{ms:.1f} ms ({ms / base:.2f}x)")
    print()
    caption = (f"`.venv/bin/python benchmarks/extract.py --frames {args.frames} --repeats "
               f"{args.repeats}` (median ms/frame, one core, decoding excluded):")
    write(args.out, table(caption, ["speed, 1280x720, one core", *(f"{k} frames" for k in kinds)],
                          [f"| {name} | {' | '.join(c)} |" for name, c in cells.items()]))


if __name__ == "__main__":
    main()
