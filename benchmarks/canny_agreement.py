"""How closely canny_fast (OpenCV suppression) follows canny_matlab (edge.m), and what each costs.

    python benchmarks/canny_agreement.py --root data/synthetic --split scenes --limit 32
    python benchmarks/canny_agreement.py --frame-only      # just the 1280x720 timings

A whole run (no --frame-only) also writes its figures as markdown to --out
(experiments/results/canny_agreement.md), which docs/extraction.md includes.

For every image of ROOT/images/SPLIT (the YOLO layout `python -m pickplace.data.synth` writes)
it compares the two edge maps on the grey image and on its Otsu binary (the paper's Canny input)
by F1, exact and with 1 px tolerance, and times both Cannys and the whole paper extractor on one
core (cv2.setNumThreads(1)). It always also times them on a drawn 1280x720 frame.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from pickplace.vision.canny import canny_fast, canny_matlab, edge_f1
from pickplace.vision.grayscale import rgb2gray
from pickplace.vision.image import read_image
from pickplace.vision.otsu import graythresh, im2bw
from pickplace.vision.paper import PaperConfig, extract_paper

IMAGE_EXT = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff"}


def best_ms(fn, repeat: int) -> float:
    """Fastest of `repeat` runs after one warm-up, in ms: the least disturbed measurement."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000)
    return min(times)


def frame_1280x720(seed: int = 0) -> np.ndarray:
    """A white sheet with 12 dark and coloured parts and sensor noise (sigma 2.5)."""
    rng = np.random.default_rng(seed)
    img = np.full((720, 1280, 3), 240, np.uint8)
    for _ in range(12):
        x, y = int(rng.integers(60, 1180)), int(rng.integers(60, 620))
        colour = tuple(int(c) for c in rng.integers(10, 170, 3))
        if rng.random() < 0.5:
            w, h = int(rng.integers(20, 70)), int(rng.integers(15, 40))
            cv2.rectangle(img, (x, y), (x + w, y + h), colour, -1)
        else:
            cv2.ellipse(img, (x, y), (int(rng.integers(10, 35)), int(rng.integers(10, 25))),
                        float(rng.integers(0, 180)), 0, 360, colour, -1)
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    return np.clip(img + rng.normal(0, 2.5, img.shape), 0, 255).astype(np.uint8)


def time_frame(bgr: np.ndarray, repeat: int) -> dict[str, float]:
    gray = rgb2gray(bgr)
    return {
        "canny_matlab": best_ms(lambda: canny_matlab(gray), repeat),
        "canny_fast": best_ms(lambda: canny_fast(gray), repeat),
        "extract_paper(matlab)": best_ms(lambda: extract_paper(bgr, PaperConfig()), repeat),
        "extract_paper(fast)": best_ms(lambda: extract_paper(bgr, PaperConfig(canny="fast")),
                                       repeat),
    }


def summary(name: str, values: list[float]) -> str:
    return f"{name:28s} median {statistics.median(values):7.3f}   min {min(values):7.3f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", type=Path, default=Path("data/synthetic"))
    ap.add_argument("--split", default="scenes")
    ap.add_argument("--limit", type=int, default=0, help="at most this many images (0: all)")
    ap.add_argument("--repeat", type=int, default=3, help="timing runs per measurement")
    ap.add_argument("--frame-only", action="store_true", help="only the 1280x720 timings")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] /
                    "experiments" / "results" / "canny_agreement.md")
    args = ap.parse_args()
    cv2.setNumThreads(1)

    frame = frame_1280x720()
    print("1280x720 frame, one core (ms, best of --repeat):")
    big = time_frame(frame, max(args.repeat, 5))
    for k, v in big.items():
        print(f"  {k:24s} {v:7.2f}")
    if args.frame_only:
        return 0

    folder = args.root / "images" / args.split
    paths = sorted(p for p in folder.glob("*") if p.suffix.lower() in IMAGE_EXT) \
        if folder.is_dir() else []
    if not paths:
        print(f"canny_agreement: no images in {folder}; make a dataset first, e.g.\n"
              f"  python -m pickplace.data.synth out={args.root}", file=sys.stderr)
        return 2
    if args.limit > 0:
        paths = paths[: args.limit]

    f1 = {k: [] for k in ("gray exact", "gray 1px", "binary exact", "binary 1px")}
    ms = {k: [] for k in ("canny_matlab", "canny_fast", "extract_paper(matlab)",
                          "extract_paper(fast)")}
    for p in paths:
        bgr = read_image(p)
        gray = rgb2gray(bgr)
        binary = im2bw(gray, graythresh(gray))
        for name, img in (("gray", gray), ("binary", binary)):
            ref, _ = canny_matlab(img)
            fast, _ = canny_fast(img)
            f1[f"{name} exact"].append(edge_f1(fast, ref, tol=0))
            f1[f"{name} 1px"].append(edge_f1(fast, ref, tol=1))
        for k, v in time_frame(bgr, args.repeat).items():
            ms[k].append(v)
    h, w = gray.shape
    print(f"\n{len(paths)} images of {folder} ({w}x{h} last), canny_fast vs canny_matlab F1:")
    for k, v in f1.items():
        print("  " + summary(k, v))
    print("ms per frame on one core (canny on the grey image; extractor with its defaults):")
    for k, v in ms.items():
        print("  " + summary(k, v))
    from results import write

    med = {k: statistics.median(v) for k, v in f1.items()}
    lim = f" --limit {args.limit}" if args.limit else ""
    text = (f"*`.venv/bin/python benchmarks/canny_agreement.py --root {args.root} --split "
            f"{args.split}{lim}` ({len(paths)} images; one core):*\n\n"
            "| canny_fast against canny_matlab | edge F1, pixel-exact | within 1 px |\n"
            "|---|---|---|\n"
            f"| on the Otsu binary (the paper extractor's input) | {med['binary exact']:.3f} | "
            f"{med['binary 1px']:.3f} |\n"
            f"| on the grey image | {med['gray exact']:.3f} | {med['gray 1px']:.3f} |\n\n"
            f"On a 1280x720 frame (best of {max(args.repeat, 5)}): canny_fast "
            f"{big['canny_fast']:.1f} ms, canny_matlab {big['canny_matlab']:.1f} ms; the paper "
            f"extractor {big['extract_paper(fast)']:.1f} ms with the fast one, "
            f"{big['extract_paper(matlab)']:.1f} ms with the faithful one.\n")
    write(args.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
