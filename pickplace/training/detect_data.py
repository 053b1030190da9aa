"""Whole frames for the learned detector: read, scaled to the net's px/cm, held out by capture run,
and turned into augmented training crops with their heatmap targets.

Each dataset of `cfg.data` (one, or a mix's sets) gives frames with their body boxes, classes,
angles (the synthetic meta's; NaN for a real label box, which has none) and the classes each frame
labels exhaustively (`data.exhaustive`, as the classifier's partial labels; a frame of `data.audit`
has the audit's boxes and classes instead). Every frame is scaled
so one cm spans `model.px_per_cm` pixels (a synthetic frame by its own meta scale, a real one by its
dataset's `px_per_cm`): the net meets parts at one size, and scale augmentation covers the error
of a user's workspace scale. Held-out frames use the classifier's rule (`kept_out`), so the
same capture runs are held out as in `data.holdout=`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
from omegaconf import DictConfig, OmegaConf

from pickplace.data.audit import frame_key, read_audit
from pickplace.data.exhaustive import audit_overrides, exhaustive_classes
from pickplace.data.sources import resolve_root
from pickplace.data.yolo import read_data_yaml, read_labels, split_images
from pickplace.detections import OTHER
from pickplace.errors import UserError
from pickplace.evaluation.load import read_meta
from pickplace.runtime.detector import heat_channels, scaled
from pickplace.training.data import audit_path, kept_out
from pickplace.vision.heatmap import Targets, build_targets


@dataclass
class DetectFrame:
    """One frame at the net's scale (RGB uint8) and its truth in those pixels."""

    set: str  # the dataset's key: data, or a mix's set name
    name: str  # image file name
    root: Path  # its dataset root (evaluation re-reads the labels there)
    split: str
    image: np.ndarray  # (H, W, 3) RGB uint8 at the net's scale
    scale: float  # net pixels per frame pixel
    boxes: np.ndarray  # (n, 4) body boxes [x, y, w, h] in net pixels
    cls: np.ndarray  # (n,) heat channel index (the OTHER channel, if any, is last), -1 for none
    angles: np.ndarray  # (n,) long-axis degrees, NaN when unknown
    labelled: np.ndarray  # (K,) bool: the heat channels this frame labels exhaustively
    touching: np.ndarray  # (n,) bool: the synthetic meta's touching flag (False when unknown)
    shape: tuple[int, int] = (0, 0)  # the frame's own (h, w) in pixels
    audit: dict | None = None  # its dataset's audit (data.audit), shared: validation scores on it
    unsure: np.ndarray | None = None  # (n, K) bool: per box the channels taught nothing inside it


def dataset_configs(cfg: DictConfig) -> dict[str, DictConfig]:
    """The datasets of a train config by key: `data`, or each set of a mix."""
    return dict(cfg.data.sets) if "sets" in cfg.data else {"data": cfg.data}


def _frame(key, root, split, path, names, classes, labelled, meta, ppcm_net, ppcm,
           audit=None, unsure_of_other=None) -> DetectFrame:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise UserError(f"{path}: not a readable image")
    h, w = bgr.shape[:2]
    m = (meta or {}).get(path.name)
    s = ppcm_net / float(m.get("px_per_cm", ppcm) if m else ppcm)
    img = scaled(bgr, s)  # RGB, exactly as deployment scales a frame
    sx, sy = img.shape[1] / w, img.shape[0] / h
    boxes = read_labels(root, split, path, w, h, audit, names)
    # An audited frame's boxes are not the generator's objects: its meta no longer describes them.
    audited = bool(audit) and frame_key(split, path.name) in audit
    objs = m["objects"] if m and not audited and len(m.get("objects", [])) == len(boxes) else None
    said = [b.class_name(names) for b in boxes]
    cls = np.array([classes.index(c) if c in classes else -1 for c in said], np.int64)
    unsure = None
    if unsure_of_other is not None:  # its OTHER boxes may be a class it never named: no peak
        unsure = np.array([unsure_of_other if c == OTHER else np.zeros(len(classes), bool)
                           for c in said], bool).reshape(-1, len(classes))
        cls[[c == OTHER for c in said]] = -1
    xywh = np.array([b.bbox for b in boxes], np.float64).reshape(-1, 4) * [sx, sy, sx, sy]
    ang = np.array([o["angle_deg"] if o.get("angle_deg") is not None else np.nan
                    for o in objs] if objs else [np.nan] * len(boxes), np.float64)
    touch = np.array([bool(o.get("touching")) for o in objs] if objs else [False] * len(boxes))
    lab = np.array([c in labelled for c in classes], bool)
    return DetectFrame(key, path.name, root, split, img, s,
                       xywh, cls, ang, lab, touch, (h, w), audit or None, unsure)


def load_frames(cfg: DictConfig, split_key: str = "split", log=sys.stderr
                ) -> tuple[list[DetectFrame], list[DetectFrame]]:
    """(training frames, held-out frames) of every dataset of `cfg.data` at the net's scale.

    With `model.other` the OTHER boxes get the last heat channel, and a frame labels OTHER in
    full when it labels every class in full and its dataset names OTHER (the synthetic frames);
    elsewhere (a real frame boxing one class, with a few audited OTHER boxes) its OTHER boxes
    teach their peaks and nothing there is taught as "no OTHER".

    A class the dataset never names (DIODE, added to a model whose data knew CAP, RES and OTHER)
    may hide in its OTHER boxes: they teach no peak, and neither that class nor OTHER inside them
    (`unsure`). Outside them the class is taught as absent where the frame boxes every part (it
    labels all its classes in full and names OTHER), and is unknown elsewhere."""
    classes = list(cfg.data.classes)
    channels = heat_channels(classes, bool(cfg.model.other))
    train, held_out = [], []
    for key, d in dataset_configs(cfg).items():
        where = "data" if key == "data" else f"data.sets.{key}"
        try:
            root = resolve_root(d.root, d.name)
        except FileNotFoundError as e:
            raise UserError(f"{where}: {e}") from None
        split = str(d[split_key])
        names = read_data_yaml(root)["names"]
        named = set(names)  # read_data_yaml gives the names as a list
        names_other = OTHER in named
        unnamed = [c for c in classes if c not in named]
        unsure = np.array([c in unnamed or c == OTHER for c in channels], bool) \
            if unnamed else None
        files = split_images(root, split)
        if not files:
            raise UserError(f"{where}: no images in {root} split {split}")
        try:
            rule = OmegaConf.to_container(d.exhaustive) if isinstance(d.exhaustive, DictConfig) \
                else str(d.exhaustive)
            audit = read_audit(a) if (a := audit_path(d)) else None
            lab = exhaustive_classes([p.name for p in files], classes, rule,
                                     f"{where}.exhaustive", audit_overrides(audit, split))
        except (ValueError, FileNotFoundError) as e:
            raise UserError(str(e).replace("data.audit=", f"{where}.audit=")) from None
        share = None  # the dataset's data.holdout, as the classifier's
        if cfg.task.get("holdout") is not None and d.group_by == "run":
            share = cfg.task.holdout  # task=detect's validation runs
        _, held, bad = kept_out(d, where, [str(p) for p in files], int(cfg.seed), share)
        meta = read_meta(root, split)
        n0, h0 = len(train) + len(held_out), len(held_out)
        for i, p in enumerate(files):
            if i in bad:
                continue
            full = lab[p.name]
            if unnamed:  # in full only where every part is boxed (then only the OTHER unsure)
                own = tuple(c for c in full if c in named)
                every = names_other and len(own) == len(classes) - len(unnamed)
                full = tuple(c for c in classes if c in own or (every and c in unnamed))
            if len(channels) > len(classes) and names_other and len(full) == len(classes):
                full = (*full, OTHER)
            f = _frame(key, root, split, p, names, channels, full, meta,
                       float(cfg.model.px_per_cm), float(d.px_per_cm), audit, unsure)
            (held_out if i in held else train).append(f)
        n = len(train) + len(held_out) - n0
        print(f"detect data: {where} {root} split {split}: {n} frames, "
              f"{len(held_out) - h0} of them held out", file=log)
    boxed = {int(k) for f in train for k in f.cls}
    missing = [c for k, c in enumerate(classes) if k not in boxed]
    if train and missing:  # a class no dataset boxes (a typo, or data that does not name it)
        raise UserError(f"data.classes: no training box of {missing[0]} in the frames of "
                        f"{', '.join(dataset_configs(cfg))}; the data's classes are "
                        "their data.yaml names (and their audits' labels)")
    return train, held_out


def _jitter_colour(rng: np.random.Generator, img: np.ndarray, a: DictConfig) -> np.ndarray:
    """White balance, exposure, contrast, blur and sensor noise: RGB uint8 -> float32 in [0, 1]."""
    gain = rng.uniform(1 - a.white_balance, 1 + a.white_balance, 3) \
        * rng.uniform(1 - a.brightness, 1 + a.brightness) / 255.0
    x = img.astype(np.float32) * gain.astype(np.float32)
    c = np.float32(rng.uniform(1 - a.contrast, 1 + a.contrast))
    x = x * c + np.float32(x.mean() * (1 - c))
    if rng.random() < a.blur_p:
        x = cv2.GaussianBlur(x, (0, 0), rng.uniform(0.3, a.blur_sigma))
    if a.noise > 0:  # OpenCV's generator, seeded from ours: 5x numpy's speed, same determinism
        noise = np.empty_like(x)
        cv2.setRNGSeed(int(rng.integers(2**31)))
        sd = float(rng.uniform(0, a.noise))
        cv2.randn(noise, (0.0,) * 3, (sd,) * 3)  # a scalar would be (sd, 0, 0): red only
        x += noise
    return np.clip(x, 0, 1, out=x)


def _flip_turn(rng, img, boxes, angles):
    """A random flip and quarter turn of an image and its boxes (angles mod 180 follow)."""
    h, w = img.shape[:2]
    boxes, angles = boxes.copy(), angles.copy()
    if rng.random() < 0.5:  # mirror left-right: x -> w - x, a direction's angle a -> -a
        img = img[:, ::-1]
        boxes[:, 0] = w - boxes[:, 0] - boxes[:, 2]
        angles = (180 - angles) % 180
    for _ in range(int(rng.integers(4))):  # np.rot90 turns counter-clockwise on screen
        h, w = img.shape[:2]
        img = np.rot90(img)
        x, y, bw, bh = boxes.T.copy()
        boxes = np.stack([y, w - x - bw, bh, bw], 1)
        angles = (angles - 90) % 180
    return np.ascontiguousarray(img), boxes, angles


def sample(rng: np.random.Generator, f: DetectFrame, crop: int, a: DictConfig, n_classes: int,
           spread: float) -> tuple[np.ndarray, Targets]:
    """One augmented crop (3, crop, crop) float32 of a frame and its targets (Gaussian peaks of
    `spread`, task.peak_spread)."""
    s = float(np.exp(rng.uniform(-np.log(a.scale), np.log(a.scale))))
    boxes = f.boxes * s
    h, w = f.image.shape[0] * s, f.image.shape[1] * s
    if len(boxes) and rng.random() < a.object_crop_p:  # most crops hold a part (frames are big)
        c = boxes[rng.integers(len(boxes))]
        x0 = c[0] + c[2] / 2 - rng.uniform(0.15, 0.85) * crop
        y0 = c[1] + c[3] / 2 - rng.uniform(0.15, 0.85) * crop
        x0, y0 = np.clip(x0, 0, max(0, w - crop)), np.clip(y0, 0, max(0, h - crop))
    else:
        x0, y0 = rng.uniform(0, max(0, w - crop)), rng.uniform(0, max(0, h - crop))
    x0, y0 = int(x0), int(y0)
    # Scale and cut in one resampling, only the crop's pixels; off the frame is grey, no part.
    # (pixel centres: a box edge at b maps to s * b - x0 when the shift carries 0.5 (s - 1))
    m = np.array([[s, 0, 0.5 * (s - 1) - x0], [0, s, 0.5 * (s - 1) - y0]], np.float64)
    img = cv2.warpAffine(f.image, m, (crop, crop), flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=(128, 128, 128))
    boxes = boxes - [x0, y0, 0, 0]
    img, boxes, angles = _flip_turn(rng, img, boxes, f.angles)
    x = _jitter_colour(rng, img, a)
    t = build_targets((crop, crop), boxes, f.cls, angles, f.labelled, n_classes, spread,
                      unsure=f.unsure)
    return x.transpose(2, 0, 1), t


def batch(rng: np.random.Generator, frames: list[DetectFrame], by_set: dict[str, list[int]],
          n: int, crop: int, a: DictConfig, n_classes: int, spread: float
          ) -> dict[str, np.ndarray]:
    """n crops, each from a dataset drawn uniformly, then a frame of it drawn uniformly (a mix's
    small real set weighs as much as its large synthetic one)."""
    sets = sorted(by_set)
    if isinstance(a, DictConfig):  # plain attributes: OmegaConf's lookups cost more than a crop
        a = SimpleNamespace(**OmegaConf.to_container(a, resolve=True))
    xs, ts = [], []
    for _ in range(n):
        idx = by_set[sets[int(rng.integers(len(sets)))]]
        x, t = sample(rng, frames[idx[int(rng.integers(len(idx)))]], crop, a, n_classes, spread)
        xs.append(x)
        ts.append(t)
    return {
        "x": np.stack(xs), "heat": np.stack([t.heat for t in ts]),
        "channel_mask": np.stack([t.channel_mask for t in ts]),
        "reg": np.stack([t.reg for t in ts]), "reg_mask": np.stack([t.reg_mask for t in ts]),
        "angle_mask": np.stack([t.angle_mask for t in ts]),
        "keep": np.stack([t.keep for t in ts]),
    }
