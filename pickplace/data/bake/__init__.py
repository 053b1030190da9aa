"""A dataset with its audit applied, as a plain YOLO copy that any other tool reads
(`python -m pickplace.data.bake`, its __main__.py).

`out` gets data.yaml (the dataset's names; a class only the audit names, such as `OTHER`, is
added after them), every split's images copied, and per frame its labels: the audit's boxes where
the audit lists the frame, else its label file byte for byte. Built beside `out` and swapped in
whole (pickplace/atomic.py): a failed bake leaves no half a dataset.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

from pickplace.atomic import build_dir
from pickplace.data.audit import FrameAudit, frame_key
from pickplace.data.yolo import (
    data_yaml_text,
    format_label,
    label_path,
    read_data_yaml,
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
