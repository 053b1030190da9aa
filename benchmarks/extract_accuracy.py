"""Feature-extraction accuracy and speed of the extractors, on synthetic scenes and real photos.

    .venv/bin/python benchmarks/extract_accuracy.py --extractor both --dataset both
        [--out experiments/results/extract_accuracy.md]

Scoring is the paper's FE rule (pickplace.evaluation.match): an object is found when exactly one
detection centre lies inside its body box; precision = found / detections; centre error = the
distance from the box centre to that one detection's centre, in cm. Timing: one core
(cv2.setNumThreads(1)), decoding excluded, median over every frame and repeat.

synthetic: data/synthetic, split `scenes` (`make data` writes it), px/cm from its meta.
partscounter: ../shared/data/partscounter (real photos, not part of the project), split `train`,
px/cm = PARTSCOUNTER_PX_PER_CM (~40, measured on the bodies) unless --px-per-cm says otherwise.
Each of its frames is labelled for one class only (`3_*` box every CAP, `1_*` every RES), so
recall is over every frame, while per-class precision counts, on that class's frames, the
detections whose centre hits a labelled box of the class: an undercount, since the other class's
parts, transistors and diodes lie there unlabelled.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pickplace.data.yolo import pixel_box, read_data_yaml, read_labels, split_images  # noqa: E402
from pickplace.evaluation.match import match_frame, score  # noqa: E402
from pickplace.vision.geometry import centres_in_boxes  # noqa: E402
from pickplace.vision.robust import (  # noqa: E402
    PARTSCOUNTER_PX_PER_CM,
    ROBUST_PARTSCOUNTER,
    RobustConfig,
    extract_robust,
)

SYNTHETIC = ROOT / "data" / "synthetic"
PARTSCOUNTER = ROOT.parent / "shared" / "data" / "partscounter"
CLASS_FRAMES = {"CAP": "3_", "RES": "1_"}  # partscounter: which frames box which class


@dataclass
class Frame:
    name: str
    bgr: np.ndarray
    boxes: np.ndarray  # (n, 4) body boxes [x, y, w, h], px


@dataclass
class Dataset:
    name: str
    frames: list[Frame]
    px_per_cm: float
    robust: RobustConfig


def load_synthetic(limit: int | None) -> Dataset | None:
    meta_path = SYNTHETIC / "meta" / "scenes.json"
    if not meta_path.is_file():
        print(f"synthetic: no scenes split under {SYNTHETIC}: run `make data` first",
              file=sys.stderr)
        return None
    meta = json.loads(meta_path.read_text())
    frames = []
    for rec in meta["images"][:limit]:
        bgr = cv2.imread(str(SYNTHETIC / "images" / "scenes" / rec["file"]), cv2.IMREAD_COLOR)
        h, w = bgr.shape[:2]
        # Scored in the whole-pixel label boxes that evaluate uses (one rounding rule).
        boxes = np.array([pixel_box(o["bbox"], w, h) for o in rec["objects"]],
                         np.float64).reshape(-1, 4)
        frames.append(Frame(Path(rec["file"]).stem, bgr, boxes))
    return Dataset("synthetic", frames, float(meta["px_per_cm"]), RobustConfig())


def load_partscounter(limit: int | None, px_per_cm: float | None) -> Dataset | None:
    if not (PARTSCOUNTER / "data.yaml").is_file():
        print(f"partscounter: not found at {PARTSCOUNTER} (real photos kept outside the "
              f"project): skipped", file=sys.stderr)
        return None
    read_data_yaml(PARTSCOUNTER)  # a clear error if the layout is off
    frames = []
    for img in split_images(PARTSCOUNTER, "train")[:limit]:
        bgr = cv2.imread(str(img), cv2.IMREAD_COLOR)
        h, w = bgr.shape[:2]
        boxes = [pixel_box(b.bbox, w, h) for b in read_labels(PARTSCOUNTER, "train", img, w, h)]
        frames.append(Frame(img.stem, bgr, np.array(boxes, np.float64).reshape(-1, 4)))
    return Dataset("partscounter", frames, px_per_cm or PARTSCOUNTER_PX_PER_CM,
                   ROBUST_PARTSCOUNTER)


def extractors(which: str, ds: Dataset):
    """(name, bgr -> blobs) for each extractor asked for and available."""
    out = []
    if which in ("robust", "both"):
        out.append(("robust", lambda bgr: extract_robust(bgr, ds.robust, px_per_cm=ds.px_per_cm)))
    if which in ("paper", "both"):
        try:
            from pickplace.vision.paper import extract_paper
        except ImportError as e:
            print(f"paper: pickplace.vision.paper not available ({e}): skipped", file=sys.stderr)
        else:
            out.append(("paper", extract_paper))
            if ds.name == "synthetic":  # the text's other order: Canny on the grey image
                from pickplace.vision.paper import PaperConfig

                grey = PaperConfig(canny_input="gray")
                out.append(("paper, Canny on the grey image",
                            lambda bgr: extract_paper(bgr, grey)))
    return out


def run(fn, ds: Dataset, repeat: int) -> tuple[list[np.ndarray], list[float]]:
    """Detection centres per frame, and every timing in ms."""
    centres, times = [], []
    for f in ds.frames:
        for _ in range(repeat):
            t0 = time.perf_counter()
            blobs = fn(f.bgr)
            times.append(1e3 * (time.perf_counter() - t0))
        centres.append(np.array([b.center for b in blobs], np.float64).reshape(-1, 2))
    return centres, times


def report(name: str, ds: Dataset, centres: list[np.ndarray], times: list[float]) -> list[str]:
    """Prints the run's line (and per class on partscounter); returns its markdown rows: the
    table's row, then the per-class notes."""
    matches = [match_frame(f.boxes, c) for f, c in zip(ds.frames, centres, strict=True)]
    sc = score(matches, [len(c) for c in centres], [ds.px_per_cm] * len(matches))
    err = float(np.median(sc.center_err)) if sc.center_err.size else float("nan")
    print(f"{name:7s} {ds.name:12s} frames {len(ds.frames):3d}  objects {sc.objects:4d}  "
          f"detections {sc.detections:5d}  found {100 * sc.recall:6.2f} %  precision "
          f"{100 * sc.precision:6.2f} %  median centre error {err:.3f} cm  "
          f"{np.median(times):5.2f} ms/frame (median)")
    h, w = ds.frames[0].bgr.shape[:2]
    row = (f"| {name} | {ds.name} ({sc.objects} labelled objects, {len(ds.frames)} frames) | "
           f"{100 * sc.recall:.1f} % | {100 * sc.precision:.1f} % | {err:.3f} cm | "
           f"{np.median(times):.1f} ({w}x{h}) |")
    notes = [per_class(name, cls, prefix, ds, centres, matches) for cls, prefix in
             CLASS_FRAMES.items()] if ds.name == "partscounter" else []
    return [row, *filter(None, notes)]


def per_class(who: str, cls: str, prefix: str, ds: Dataset, centres, matches) -> str | None:
    """Recall and precision on the frames labelled for one class (printed; returned as a
    markdown line)."""
    idx = [k for k, f in enumerate(ds.frames) if f.name.startswith(prefix)]
    if not idx:
        return None
    objects = sum(len(ds.frames[k].boxes) for k in idx)
    found = sum(matches[k].found for k in idx)
    dets = sum(len(centres[k]) for k in idx)
    hits = sum(int(centres_in_boxes(ds.frames[k].boxes, centres[k]).any(axis=0).sum())
               for k in idx)
    print(f"        {cls} on {len(idx)} {prefix}* frames: {objects} objects, found "
          f"{100 * found / max(objects, 1):5.2f} %; of {dets} detections {hits} "
          f"({100 * hits / max(dets, 1):5.2f} %) hit a labelled {cls} (found/detections "
          f"{100 * found / max(dets, 1):5.2f} %), {dets - hits} fall on nothing labelled")
    return (f"- {who}: {cls} on the {len(idx)} `{prefix}*` frames: {objects} objects, "
            f"found {100 * found / max(objects, 1):.1f} %; {100 * hits / max(dets, 1):.1f} % "
            f"of the {dets} detections hit a labelled {cls}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--extractor", choices=("robust", "paper", "both"), default="both")
    ap.add_argument("--dataset", choices=("synthetic", "partscounter", "both"), default="both")
    ap.add_argument("--limit", type=int, default=None, help="first N frames of each dataset")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per frame")
    ap.add_argument("--px-per-cm", type=float, default=None, help="partscounter scale override")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] /
                    "experiments" / "results" / "extract_accuracy.md",
                    help="the markdown table (written whole, when every dataset asked for ran)")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)  # the speed target is for one core
    datasets = []
    if args.dataset in ("synthetic", "both"):
        ds = load_synthetic(args.limit)
        if ds is None and args.dataset == "synthetic":
            return 2
        datasets.append(ds)
    if args.dataset in ("partscounter", "both"):
        ds = load_partscounter(args.limit, args.px_per_cm)
        if ds is None and args.dataset == "partscounter":
            return 2
        datasets.append(ds)
    rows, notes = [], []
    for ds in filter(None, datasets):
        print(f"# {ds.name}: {len(ds.frames)} frames at {ds.px_per_cm:.3f} px/cm")
        for name, fn in extractors(args.extractor, ds):
            centres, times = run(fn, ds, args.repeat)
            row, *more = report(name, ds, centres, times)
            rows.append(row)
            notes += more
    if not rows:
        return 2
    # the docs' command only (every extractor on the whole of both datasets): a partial run
    # prints, and leaves the docs' table as it was
    whole = args.limit is None and args.extractor == args.dataset == "both" and all(datasets)
    if whole:
        from results import table, write

        per = ("\nPer class on partscounter (each frame labels one class only):\n\n"
               + "\n".join(notes) + "\n" if notes else "")
        write(args.out, table(f"`.venv/bin/python benchmarks/extract_accuracy.py --extractor "
                              f"{args.extractor} --dataset {args.dataset}` (one core, decoding "
                              "excluded, median ms):", ["extractor", "data", "found", "precision",
                                                       "median centre error", "ms/frame"], rows,
                              per))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
