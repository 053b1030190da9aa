"""The shared extraction dataset: classifier crops from a YOLO-layout dataset, cached on disk.

A crop comes either from the label box (`crops="labels"`: the paper's separate classifier test)
or from the extractor's blob that is the one detection inside that label box (`crops="extractor"`:
what the system really feeds the classifier; for the paper's single-part photos, the object's
blob), or from both (`crops="both"`: two views of each object, so one model serves label boxes and
the extractor's looser boxes alike; folds keep an image's crops together). Every setting that
shapes a crop goes into the cache key, so a changed setting never reuses stale crops.

Each crop carries a target per class: 1, 0 or unknown (NaN), for the partial-label cost
(`models/cost.py`). A label box is 1 for its class and 0 for the others; with `negatives`, a box of
a class outside `classes` (the synthetic OTHER distractors) is 0 for all, and every extractor blob
whose centre lies in no label box becomes a crop that is 0 for the classes its frame labels in full
(`data/exhaustive.py`) and unknown for the rest: the tray edges, leads and unlabelled parts that
the classifier must learn to reject. A blob inside a box counts as that box (it is its blob crop
with `crops=extractor|both`, and never a negative).

With `audit` (an audit file, `data.audit`), the frames it lists have its boxes and its own
exhaustive classes instead of their label files' and the rule's; its boxes go by class name, so a
name the dataset lacks (`OTHER`) is a box of another class.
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
from pickplace.data.audit import read_audit
from pickplace.data.exhaustive import audit_overrides, exhaustive_classes
from pickplace.data.yolo import pixel_box, read_data_yaml, read_labels, split_images
from pickplace.paper import PX_PER_CM_96DPI
from pickplace.vision.geometry import centres_in_boxes
from pickplace.vision.image import read_image
from pickplace.vision.preprocess import preprocess

CROP_SOURCES = ("extractor", "labels", "both")
CROP_VERSION = 3  # bump when the crop code changes in a way that the settings do not show
# 2: label boxes by yolo.pixel_box (an edge within 0.01 px of a whole pixel is on it)
# 3: per-class targets (partial labels) stored beside the class index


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
    negatives: bool = False  # also the blobs on no label box and boxes of other classes
    exhaustive: Any = "all"  # which classes each frame labels in full (data/exhaustive.py)
    label_pad: tuple[float, float] = (0.0, 0.0)  # label boxes grown by U(lo, hi) x size a side
    audit: str | None = None  # an audit file (data/audit.py): its frames' boxes and exhaustive

    @property
    def uses_extractor(self) -> bool:
        return self.crops != "labels" or self.negatives

    def key(self, files: list[Path]) -> str:
        """A hash of the settings and of the input files' names, sizes and times."""
        d = asdict(self)
        d["root"] = str(Path(self.root).resolve())
        d["extractor"] = dict(self.extractor) if self.uses_extractor else None
        d["exhaustive"] = self.exhaustive if self.negatives else None
        if not any(self.label_pad):  # unpadded: the key (and cache) of before the setting
            del d["label_pad"]
        if self.audit is None:  # no audit: the key (and cache) of before the setting
            del d["audit"]
        else:  # what the audit says, not where it lies: a changed audit is new crops
            p = Path(self.audit)
            d["audit"] = hashlib.sha256(p.read_bytes()).hexdigest() if p.exists() else None
        d["files"] = [(p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in files]
        d["version"] = CROP_VERSION
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


@dataclass
class CropSet:
    """Crops with their labels and where each came from."""

    x: np.ndarray  # (n, size, size) float32 in [0, 1], white background = 1
    y: np.ndarray  # (n,) int64 index into `classes`; -1: no class (a negative)
    classes: list[str]
    image: np.ndarray  # (n,) int64 index into `files`
    box: np.ndarray  # (n, 4) int64 crop box [x, y, w, h] in image pixels
    files: list[str]  # image names, relative to the split folder
    stats: dict[str, int] = field(default_factory=dict)
    t: np.ndarray | None = None  # (n, K) float32 targets 1/0, NaN unknown; None: one-hot of y

    def __post_init__(self) -> None:
        if self.t is None:
            k = len(self.classes)
            self.t = np.eye(k, dtype=np.float32)[self.y].reshape(-1, k)

    def subset(self, keep: np.ndarray, **stats) -> CropSet:
        """The crops where `keep` (a mask or indices), the stats updated with `stats`."""
        return CropSet(self.x[keep], self.y[keep], self.classes, self.image[keep], self.box[keep],
                       self.files, {**self.stats, **stats}, self.t[keep])

    @classmethod
    def concat(cls, parts: Mapping[str, CropSet]) -> CropSet:
        """Several datasets' crops as one (a data mix), in the order given.

        Each part's image indices move past the files before it, and its file names get its key
        (`real/1_1782...jpg`): names stay unique across datasets and say where they came from.
        The stats add up. The parts must share their classes, in one order.
        """
        if not parts:
            raise ValueError("CropSet.concat: no parts")
        items = list(parts.values())
        classes = items[0].classes
        for key, p in parts.items():
            if list(p.classes) != list(classes):
                raise ValueError(f"CropSet.concat: {key} has classes {p.classes}, not {classes}")
        offsets = np.cumsum([0] + [len(p.files) for p in items[:-1]])
        stats: dict[str, int] = {}
        for p in items:
            for k, v in p.stats.items():
                stats[k] = stats.get(k, 0) + v
        return cls(
            x=np.concatenate([p.x for p in items]),
            y=np.concatenate([p.y for p in items]),
            classes=list(classes),
            image=np.concatenate([p.image + o for p, o in zip(items, offsets, strict=True)]),
            box=np.concatenate([p.box for p in items]),
            files=[f"{key}/{f}" for key, p in parts.items() for f in p.files],
            stats=stats,
            t=np.concatenate([p.t for p in items]),
        )


def _padded(box, pad: tuple[float, float], key: tuple[int, int], w: int, h: int):
    """A label box grown on every side by its own U(lo, hi) share of its size, inside the image.

    People box parts loosely (partscounter's resistor boxes are ~1.5x the body); a model trained
    on exact synthetic boxes learns their tight framing. The draw is seeded by (image, object),
    so the crops, and their cache, stay deterministic.
    """
    if not any(pad):
        return box
    x, y, bw, bh = box
    left, top, right, bottom = np.random.default_rng(key).uniform(*pad, 4)
    x0, y0 = max(int(round(x - left * bw)), 0), max(int(round(y - top * bh)), 0)
    x1, y1 = min(int(round(x + bw + right * bw)), w), min(int(round(y + bh + bottom * bh)), h)
    return [x0, y0, x1 - x0, y1 - y0]


def collect(spec: CropSpec, files: list[Path] | None = None, log=sys.stderr) -> CropSet:
    """Read every image of the split and cut its crops (no cache)."""
    from pickplace.vision.extractors import make_extractor

    root = Path(spec.root)
    names = read_data_yaml(root)["names"]
    if not any(c in names for c in spec.classes):
        raise ValueError(f"{root}: none of the classes {list(spec.classes)} in its names {names}")
    files = files if files is not None else split_images(root, spec.split)
    if spec.crops not in CROP_SOURCES:
        raise ValueError(f"crops={spec.crops!r}: choose one of {list(CROP_SOURCES)}")
    audit = read_audit(spec.audit) if spec.audit else None
    full = exhaustive_classes([p.name for p in files], spec.classes, spec.exhaustive,
                              overrides=audit_overrides(audit, spec.split))
    k_of = {c: k for k, c in enumerate(spec.classes)}  # by name: audited boxes carry theirs
    ex = make_extractor(spec.extractor, spec.px_per_cm) if spec.uses_extractor else None
    n_cls = len(spec.classes)
    out: list[tuple] = []  # (crop, target, image, box)

    def cut(bgr: np.ndarray, box, target: np.ndarray, i: int) -> None:
        x, y, bw, bh = box
        # The crop is made gray by preprocess, pixel by pixel as the frame would be.
        out.append((preprocess(bgr[y : y + bh, x : x + bw], spec.preprocess, spec.size),
                    target, i, box))

    stats = {"images": 0, "skipped_images": 0, "objects": 0, "no_single_blob": 0,
             "other_boxes": 0, "negatives": 0}
    for i, path in enumerate(files):
        try:
            bgr = read_image(path)
            h, w = bgr.shape[:2]
            boxes = read_labels(root, spec.split, path, w, h, audit, names)
        except ValueError as e:
            print(f"crops: skipped {path}: {e}", file=log)
            stats["skipped_images"] += 1
            continue
        stats["images"] += 1
        # Objects: boxes of the classes (target one-hot) and, with negatives, of other classes
        # (known to be none of them: all 0).
        objs = []
        box_names = [b.class_name(names) for b in boxes]
        for b, c in zip(boxes, box_names, strict=True):
            if c in k_of:
                objs.append((pixel_box(b.bbox, w, h), np.eye(n_cls, dtype=np.float32)[k_of[c]]))
            elif spec.negatives:
                objs.append((pixel_box(b.bbox, w, h), np.zeros(n_cls, np.float32)))
                stats["other_boxes"] += 1
        stats["objects"] += sum(c in k_of for c in box_names)
        if not objs and not spec.negatives:
            continue
        blobs, inside = [], np.zeros((len(objs), 0), bool)
        if ex is not None:
            blobs = ex(bgr)
            centres = np.array([b.center for b in blobs]).reshape(-1, 2)
            inside = centres_in_boxes(np.array([o[0] for o in objs]).reshape(-1, 4), centres)
        for k, (box, target) in enumerate(objs):
            crop_boxes = [_padded(box, spec.label_pad, (i, k), w, h)] if spec.crops != "extractor" \
                else []
            if spec.crops != "labels":
                hit = np.nonzero(inside[k])[0]
                if len(hit) == 1:
                    crop_boxes.append(blobs[int(hit[0])].bbox)
                else:
                    stats["no_single_blob"] += 1
            for cb in crop_boxes:
                cut(bgr, cb, target, i)
        if spec.negatives:
            # A blob on no box: 0 for the classes this frame boxes in full, unknown for the rest.
            neg = np.array([np.float32(0) if c in full[path.name] else np.nan
                            for c in spec.classes], np.float32)
            if not np.isnan(neg).all():
                for j in np.nonzero(~inside.any(axis=0))[0]:
                    cut(bgr, blobs[int(j)].bbox, neg, i)
                    stats["negatives"] += 1
    size = spec.size
    t = np.array([o[1] for o in out], np.float32).reshape(-1, n_cls)
    pos = np.nan_to_num(t, nan=0.0)
    return CropSet(
        x=np.asarray([o[0] for o in out], np.float32).reshape(-1, size, size),
        y=np.where(pos.max(1, initial=0) >= 1, pos.argmax(1), -1).astype(np.int64),
        classes=list(spec.classes),
        image=np.asarray([o[2] for o in out], np.int64),
        box=np.asarray([o[3] for o in out], np.int64).reshape(-1, 4),
        files=[p.name for p in files],
        stats=stats,
        t=t,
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
            z["x"], z["y"], meta["classes"], z["image"], z["box"], meta["files"], meta["stats"],
            z["t"],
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
        lambda f: np.savez(f, x=cs.x, y=cs.y, t=cs.t, image=cs.image, box=cs.box,
                           meta=np.array(meta)),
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
