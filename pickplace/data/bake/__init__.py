"""A dataset with its audit applied, as a plain YOLO copy that any other tool reads
(`python -m pickplace.data.bake`, its __main__.py).

`out` gets data.yaml (the dataset's names; a class only the audit names, such as `OTHER`, is
added after them), every split's images copied, and per frame its labels: the audit's boxes where
the audit lists the frame, else its label file byte for byte. Built beside `out` and swapped in
whole (pickplace/atomic.py): a failed bake leaves no half a dataset.
"""

from __future__ import annotations

import shutil
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

from pickplace.atomic import build_dir
from pickplace.data.audit import FrameAudit, frame_key
from pickplace.data.yolo import (
    data_yaml_text,
    format_label,
    label_path,
    read_data_yaml,
    read_labels,
    split_images,
)
from pickplace.errors import UserError


def splits_of(root: Path) -> list[str]:
    """The dataset's splits: the folders under `images/`, sorted."""
    folder = Path(root) / "images"
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def class_names(names: Sequence[str], audit: Mapping[str, FrameAudit]) -> list[str]:
    """The dataset's names, then each class only the audit names, in sorted order (stable ids)."""
    extra = sorted({b.label for f in audit.values() for b in f.boxes} - set(names))
    return [*names, *extra]


def audited_label_text(f: FrameAudit, names: Sequence[str]) -> str:
    """An audited frame's label file: its boxes clipped to the image (the audit allows 1 px)."""
    lines = []
    for b in f.boxes:
        x, y, w, h = b.bbox
        x0, y0 = min(max(x, 0.0), f.width), min(max(y, 0.0), f.height)
        x1, y1 = min(max(x + w, 0.0), f.width), min(max(y + h, 0.0), f.height)
        if x1 > x0 and y1 > y0:
            lines.append(format_label(names.index(b.label), (x0, y0, x1 - x0, y1 - y0),
                                      f.width, f.height))
    return "".join(line + "\n" for line in lines)


def bake(root: Path, audit: Mapping[str, FrameAudit], out: Path) -> tuple[int, int]:
    """Write the baked copy of `root` to `out`; (frames, audited frames)."""
    names = class_names(read_data_yaml(root)["names"], audit)
    splits = splits_of(root)
    files = {s: split_images(root, s) for s in splits}
    known = {frame_key(s, p.name) for s, ps in files.items() for p in ps}
    stray = sorted(set(audit) - known)
    if stray:
        raise UserError(f"data.audit: frame {stray[0]} is not in {root} "
                        f"({len(stray)} audited frames are not): an audit of another dataset?")
    n = k = 0
    with build_dir(out) as tmp:
        (tmp / "data.yaml").write_text(data_yaml_text(names, splits, f"baked from {root}"))
        for s, paths in files.items():
            (tmp / "images" / s).mkdir(parents=True)
            (tmp / "labels" / s).mkdir(parents=True)
            for p in paths:
                shutil.copyfile(p, tmp / "images" / s / p.name)
                dst, fa = label_path(tmp, s, p), audit.get(frame_key(s, p.name))
                if fa is not None:
                    dst.write_text(audited_label_text(fa, names))
                    k += 1
                elif (src := label_path(root, s, p)).is_file():
                    shutil.copyfile(src, dst)
                n += 1
    return n, k


def changes(root: Path, audit: Mapping[str, FrameAudit]) -> dict:
    """What an audit changes in a dataset's labels: boxes added per class (by a proposal or by
    hand), label boxes relabelled (`RES->CAP`) or removed, junk regions, and the frames whose
    boxes differ from their label file's at all (bake's summary line, the README's audit table)."""
    names = read_data_yaml(root)["names"]
    added: Counter = Counter()
    relabelled: Counter = Counter()
    removed: Counter = Counter()
    frames = checked = rejected = 0
    for key, f in audit.items():
        split, _, name = key.partition("/")
        shipped = {tuple(round(v, 1) for v in b.bbox): b.class_name(names) or str(b.cls)
                   for b in read_labels(root, split, Path(root) / "images" / split / name,
                                        f.width, f.height)}
        kept = set()
        for b in f.boxes:
            at = tuple(round(v, 1) for v in b.bbox)
            if b.source == "label" and at in shipped:
                kept.add(at)
                if shipped[at] != b.label:
                    relabelled[f"{shipped[at]}->{b.label}"] += 1
            else:
                added[b.label] += 1
            checked += b.checked
        removed.update(c for at, c in shipped.items() if at not in kept)
        rejected += len(f.rejected)
        was = sorted((c, at) for at, c in shipped.items())
        frames += was != sorted((b.label, tuple(round(v, 1) for v in b.bbox)) for b in f.boxes)
    return {"frames_audited": len(audit), "frames_changed": frames,
            "added": dict(sorted(added.items())), "relabelled": dict(sorted(relabelled.items())),
            "removed": dict(sorted(removed.items())), "checked": checked, "rejected": rejected}


def changes_line(c: Mapping) -> str:
    """`changes` in one line."""
    def part(d: Mapping) -> str:
        return ", ".join(f"{k} {v}" for k, v in d.items()) or "none"

    return (f"{c['frames_audited']} frames audited, {c['frames_changed']} changed; boxes added: "
            f"{part(c['added'])}; relabelled: {part(c['relabelled'])}; removed: "
            f"{part(c['removed'])}; junk regions {c['rejected']}")
