"""Reading a split for Table 2: its label boxes, which classes each frame labels, the predictions
line of each image and the generator's true centres (`meta/`), scored by `score.py`."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from pickplace.data.audit import FrameAudit, frame_key
from pickplace.data.exhaustive import rule_for
from pickplace.data.sources import keep_only
from pickplace.data.yolo import (
    label_path,
    meta_path,
    pixel_box,
    read_data_yaml,
    read_labels,
    split_images,
)
from pickplace.evaluation.score import Evaluation, Frame, score_frame


def resolve_partial(
    images: Sequence[str], classes: Sequence[str], partial: str, mapping: Mapping[str, Sequence]
) -> tuple[str, dict[str, tuple[str, ...]]]:
    """('none'|'prefix', image name -> classes it labels). `mapping`'s keys are image-name
    patterns, globs (`3_*`) or prefixes (`3_`), matched as data/exhaustive.py's `rule_for` does:
    the longest wins. `auto`: prefix when every name matches a key, else none."""
    if partial not in ("auto", "none", "prefix"):
        raise ValueError(f"partial={partial!r}: choose auto, none or prefix")
    rules = {n: rule_for(n, mapping) for n in images}
    if partial == "auto":
        partial = "prefix" if images and all(r is not None for r in rules.values()) else "none"
    out = {}
    for name in images:
        # Unlike training's rule, a frame no key names is taken as fully labelled: evaluate's
        # `partial` contract, so that a mapping meant for other frames costs no scores here.
        rule = rules[name] if partial == "prefix" else None
        want = set(classes if rule is None else rule)
        out[name] = tuple(c for c in classes if c in want)
    return partial, out


def match_records(images: Sequence[Path], records: Sequence[dict]):
    """(image name -> record, warnings, unknown image strings): by file name, else by stem."""
    by_name = {p.name: p.name for p in images}
    by_stem = {p.stem: p.name for p in images}
    got, warnings, unknown = {}, [], []
    for rec in records:
        p = Path(rec["image"])
        name = by_name.get(p.name) or by_stem.get(p.stem)
        if name is None:
            unknown.append(rec["image"])
        elif name in got:
            warnings.append(f"{rec['image']}: a second line for {name}, ignored")
        else:
            got[name] = rec
    if unknown:
        more = f" (+{len(unknown) - 3} more)" if len(unknown) > 3 else ""
        warnings.append(
            f"{len(unknown)} predictions line(s) for images not in the split, ignored: "
            + ", ".join(unknown[:3])
            + more
        )
    return got, warnings, unknown


def read_meta(root: Path, split: str) -> dict[str, dict] | None:
    """meta/<split>.json (the synthetic generator's truth) by image file name, when present."""
    path = meta_path(root, split)
    if not path.is_file():
        return None
    try:
        meta = json.loads(path.read_text())
        return {Path(im["file"]).name: im for im in meta["images"]}
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: not a meta file with images[].file ({e})") from None


def read_frame(
    root: Path,
    split: str,
    image: Path,
    names: list[str],
    labelled: tuple[str, ...],
    rec: dict | None,
    meta: dict | None,
    audit: Mapping[str, FrameAudit] | None = None,
) -> tuple[Frame, str | None]:
    """One image's frame (boxes of the classes it labels) and a warning, if any. A frame of
    `audit` is scored on the audit's boxes (`labelled`: the classes it boxes in full)."""
    size = rec or meta or {"width": 1, "height": 1}  # sizes matter only to place detections
    w, h = size["width"], size["height"]
    fa = audit.get(frame_key(split, image.name)) if audit else None
    if fa is not None:
        meta = None  # the generator's centres pair with its own boxes, not a person's
    boxes = read_labels(root, split, image, w, h, audit, names)
    for b in boxes:
        if b.class_name(names) is None:
            lp = label_path(root, split, image)
            raise ValueError(f"{lp}: class id {b.cls} is not among data.yaml names {names}")
    label_of = [b.class_name(names) for b in boxes]
    keep = [k for k, c in enumerate(label_of) if c in labelled]
    drop = [k for k, c in enumerate(label_of) if c not in labelled]  # what false picks lie on
    centers, warning = None, None
    if meta is not None:
        objs = meta.get("objects", [])
        if len(objs) == len(boxes):
            centers = np.array([objs[k]["center_cm"] for k in keep], np.float64).reshape(-1, 2)
        else:
            warning = f"{image.name}: meta lists {len(objs)} objects, labels {len(boxes)}; no cm"
    frame = Frame(
        image=image.name,
        # The label box in whole pixels, as the model was trained on and is served for it.
        boxes=np.array([pixel_box(boxes[k].bbox, w, h) for k in keep], np.float64).reshape(-1, 4),
        labels=tuple(label_of[k] for k in keep),
        labelled=labelled,
        detections=None if rec is None else rec["detections"],
        centers_cm=centers,
        unscored=np.array([pixel_box(boxes[k].bbox, w, h) for k in drop],
                          np.float64).reshape(-1, 4),
        unscored_labels=tuple(str(label_of[k]) for k in drop),
    )
    return frame, warning


def evaluate_split(
    records: Sequence[dict],
    root: str | Path,
    split: str,
    classes: Sequence[str],
    partial: str = "auto",
    mapping: Mapping[str, Sequence] | None = None,
    only: set[str] | None = None,
    audit: Mapping[str, FrameAudit] | None = None,
) -> Evaluation:
    """Score predictions records (the JSONL contract) against a YOLO split's labels.

    `only` (image names or stems) restricts the split, e.g. to a run's held-out frames; the
    frames of `audit` (data/audit.py) are scored on its boxes and exhaustive classes."""
    root = Path(root)
    names = read_data_yaml(root)["names"]
    bad = [c for c in classes if c not in names]
    if not classes or bad:
        raise ValueError(f"classes={list(classes)}: {bad or 'none'} not in {root}/data.yaml names")
    images = keep_only(split_images(root, split), only)
    mode, labelled = resolve_partial([p.name for p in images], classes, partial, mapping or {})
    for p in images:  # an audited frame says itself which classes it boxes in full
        fa = audit.get(frame_key(split, p.name)) if audit else None
        if fa is not None:
            labelled[p.name] = tuple(c for c in classes if c in fa.exhaustive)
    got, warnings, unknown = match_records(images, records)
    meta = read_meta(root, split)
    scenes, frames = [], []
    for p in images:
        m = None if meta is None else meta.get(p.name)
        frame, warn = read_frame(root, split, p, names, labelled[p.name], got.get(p.name), m,
                                 audit)
        warnings += [warn] if warn else []
        scenes.append(score_frame(frame, classes))
        frames.append(frame)
    missing = [p.name for p in images if p.name not in got]
    if missing:
        warnings.append(
            f"{len(missing)} image(s) without a predictions line, counted as all "
            f"missed: " + ", ".join(missing[:3]) + (" ..." if len(missing) > 3 else "")
        )
    return Evaluation(scenes, list(classes), mode, warnings, missing, unknown, frames, images)
