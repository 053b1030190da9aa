"""The shared extraction dataset: classifier crops from a YOLO-layout dataset, cached on disk.

A crop comes either from the label box (`crops="labels"`: the paper's separate classifier test)
or from the extractor's blob that is the one detection inside that label box (`crops="extractor"`:
what the system really feeds the classifier; for the paper's single-part photos, the object's
blob), or from both (`crops="both"`: two views of each object, so one model serves label boxes and
the extractor's looser boxes alike; folds keep an image's crops together). Every setting that
shapes a crop goes into the cache key, so a changed setting never reuses stale crops.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from pickplace.atomic import write_file
from pickplace.data.yolo import pixel_box, read_data_yaml, read_labels, split_images
from pickplace.paper import PX_PER_CM_96DPI
from pickplace.vision.geometry import centres_in_boxes
from pickplace.vision.image import read_image
from pickplace.vision.preprocess import preprocess

CROP_SOURCES = ("extractor", "labels", "both")
CROP_VERSION = 2  # bump when the crop code changes in a way that the settings do not show
# 2: label boxes by yolo.pixel_box (an edge within 0.01 px of a whole pixel is on it)


@dataclass(frozen=True)
class CropSpec:
    """Everything that shapes a crop (and so the cache key)."""

    root: str
    split: str = "train"
    classes: tuple[str, ...] = ("CAP", "RES")
    crops: str = "extractor"  # "extractor" | "labels" | "both"
    extractor: Mapping[str, Any] = field(default_factory=lambda: {"name": "robust"})
    preprocess: str = "resize"  # "resize" (Model 1) | "center" (Model 2)
    size: int = 20
    px_per_cm: float = PX_PER_CM_96DPI

    def key(self, files: list[Path]) -> str:
        """A hash of the settings and of the input files' names, sizes and times."""
        d = asdict(self)
        d["root"] = str(Path(self.root).resolve())
        d["extractor"] = dict(self.extractor) if self.crops != "labels" else None
        d["files"] = [(p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in files]
        d["version"] = CROP_VERSION
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


@dataclass
class CropSet:
    """Crops with their labels and where each came from."""

    x: np.ndarray  # (n, size, size) float32 in [0, 1], white background = 1
    y: np.ndarray  # (n,) int64 index into `classes`
    classes: list[str]
    image: np.ndarray  # (n,) int64 index into `files`
    box: np.ndarray  # (n, 4) int64 crop box [x, y, w, h] in image pixels
    files: list[str]  # image names, relative to the split folder
    stats: dict[str, int] = field(default_factory=dict)


def collect(spec: CropSpec, files: list[Path] | None = None, log=sys.stderr) -> CropSet:
    """Read every image of the split and cut its crops (no cache)."""
    from pickplace.vision.extractors import make_extractor

    root = Path(spec.root)
    names = read_data_yaml(root)["names"]
    wanted = {names.index(c): k for k, c in enumerate(spec.classes) if c in names}
    if not wanted:
        raise ValueError(f"{root}: none of the classes {list(spec.classes)} in its names {names}")
    files = files if files is not None else split_images(root, spec.split)
    if spec.crops not in CROP_SOURCES:
        raise ValueError(f"crops={spec.crops!r}: choose one of {list(CROP_SOURCES)}")
    ex = make_extractor(spec.extractor, spec.px_per_cm) if spec.crops != "labels" else None
    xs, ys, imgs, boxes = [], [], [], []
    stats = {"images": 0, "skipped_images": 0, "objects": 0, "no_single_blob": 0}
    for i, path in enumerate(files):
        try:
            bgr = read_image(path)
            h, w = bgr.shape[:2]
            labels = [b for b in read_labels(root, spec.split, path, w, h) if b.cls in wanted]
        except ValueError as e:
            print(f"crops: skipped {path}: {e}", file=log)
            stats["skipped_images"] += 1
            continue
        stats["images"] += 1
        stats["objects"] += len(labels)
        if not labels:
            continue
        label_boxes = [pixel_box(b.bbox, w, h) for b in labels]
        if ex is not None:
            blobs = ex(bgr)
            centres = np.array([b.center for b in blobs]).reshape(-1, 2)
            inside = centres_in_boxes(np.array(label_boxes), centres)
        for k, lab in enumerate(labels):
            crop_boxes = [label_boxes[k]] if spec.crops != "extractor" else []
            if ex is not None:
                hit = np.nonzero(inside[k])[0]
                if len(hit) == 1:
                    crop_boxes.append(blobs[int(hit[0])].bbox)
                else:
                    stats["no_single_blob"] += 1
            for box in crop_boxes:
                bx, by, bw, bh = box
                # The crop is made gray by preprocess, pixel by pixel as the frame would be.
                xs.append(preprocess(bgr[by : by + bh, bx : bx + bw], spec.preprocess, spec.size))
                ys.append(wanted[lab.cls])
                imgs.append(i)
                boxes.append(box)
    size = spec.size
    return CropSet(
        x=np.asarray(xs, np.float32).reshape(-1, size, size),
        y=np.asarray(ys, np.int64),
        classes=list(spec.classes),
        image=np.asarray(imgs, np.int64),
        box=np.asarray(boxes, np.int64).reshape(-1, 4),
        files=[p.name for p in files],
        stats=stats,
    )


def load(spec: CropSpec, cache_dir: str | Path | None = "data/cache", log=sys.stderr) -> CropSet:
    """Crops for `spec`, from the cache when its key matches, else collected and cached."""
    files = split_images(Path(spec.root), spec.split)
    if cache_dir is None:
        return collect(spec, files, log)
    cache = Path(cache_dir) / f"crops-{spec.key(files)}.npz"
    if cache.exists():
        z = np.load(cache, allow_pickle=False)
        meta = json.loads(str(z["meta"]))
        return CropSet(
            z["x"], z["y"], meta["classes"], z["image"], z["box"], meta["files"], meta["stats"]
        )
    cs = collect(spec, files, log)
    cache.parent.mkdir(parents=True, exist_ok=True)
    meta = json.dumps(
        {"classes": cs.classes, "files": cs.files, "stats": cs.stats, "spec": asdict(spec)},
        default=str,
    )
    # Atomic: a killed run never leaves a half-written cache entry.
    write_file(
        cache,
        lambda f: np.savez(f, x=cs.x, y=cs.y, image=cs.image, box=cs.box, meta=np.array(meta)),
    )
    return cs


class CropDataset(Dataset):
    """(crop tensor 1 x size x size, label) pairs for torch."""

    def __init__(self, crops: CropSet):
        self.crops = crops
        self.x = torch.from_numpy(crops.x).unsqueeze(1)
        self.y = torch.from_numpy(crops.y)

    def __len__(self) -> int:
        return len(self.y)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.x[i], self.y[i]
