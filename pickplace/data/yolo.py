"""Read and write the Ultralytics YOLO dataset layout.

`data.yaml` (`path`, one key per split, `names`), `images/<split>/`, and `labels/<split>/<stem>.txt`
with one `class cx cy w h` line per box, normalised to [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from pickplace.data.audit import FrameAudit, frame_key

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
# A box edge this close to a whole pixel is on it: a label line prints 6 decimals of the image
# size, so an edge drawn on pixel 100 reads back as 99.9997 and must not take in pixel 99 too.
EDGE_TOL_PX = 0.01


@dataclass(frozen=True)
class Box:
    """One labelled box in pixels: class id and `[xmin, ymin, w, h]` (floats, as labelled).

    An audited box (`data.audit`) also carries its class name: a class the dataset's names lack
    (the studio's `OTHER`) keeps its name with `cls` -1."""

    cls: int
    bbox: tuple[float, float, float, float]
    name: str | None = None

    def class_name(self, names: Sequence[str]) -> str | None:
        """The box's class name: its own, else `names[cls]` (None: no such id)."""
        if self.name is not None:
            return self.name
        return names[self.cls] if 0 <= self.cls < len(names) else None


def format_label(cls: int, bbox, width: int, height: int) -> str:
    """A label line for a pixel box `[xmin, ymin, w, h]` in an image of `width` x `height`."""
    x, y, w, h = bbox
    cx, cy = (x + w / 2) / width, (y + h / 2) / height
    return f"{cls} {cx:.6f} {cy:.6f} {w / width:.6f} {h / height:.6f}"


def parse_labels(text: str, width: int, height: int, source: str = "labels") -> list[Box]:
    """Parse a label file's text into pixel boxes; a malformed line raises ValueError naming it."""
    boxes = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        parts = line.split()
        try:
            if len(parts) != 5:
                raise ValueError
            cls = int(parts[0])
            cx, cy, w, h = (float(v) for v in parts[1:])
        except ValueError:
            raise ValueError(
                f"{source}:{n}: expected 'class cx cy w h', got {line.strip()!r}"
            ) from None
        if cls < 0 or not all(0.0 <= v <= 1.0 for v in (cx, cy, w, h)):
            raise ValueError(f"{source}:{n}: values out of range in {line.strip()!r}")
        boxes.append(Box(cls, ((cx - w / 2) * width, (cy - h / 2) * height, w * width, h * height)))
    return boxes


def pixel_box(bbox, width: int, height: int) -> tuple[int, int, int, int]:
    """The label box as whole pixels `[x, y, w, h]`: every pixel the labelled body touches (edges
    floor / ceil, `EDGE_TOL_PX` from a whole pixel counting as on it), inside the image, >= 1 px.

    The one rounding rule for a label box: the crop a model is trained on (`crops.py`), the crop
    it is served for a label box (`predict detector=labels`) and the box evaluation scores in."""
    x, y, w, h = (float(v) for v in bbox)
    x0 = min(max(math.floor(x + EDGE_TOL_PX), 0), width - 1)
    y0 = min(max(math.floor(y + EDGE_TOL_PX), 0), height - 1)
    x1 = min(max(math.ceil(x + w - EDGE_TOL_PX), x0 + 1), width)
    y1 = min(max(math.ceil(y + h - EDGE_TOL_PX), y0 + 1), height)
    return x0, y0, x1 - x0, y1 - y0


def read_data_yaml(root: Path) -> dict:
    """The dataset's `data.yaml` with `names` as a list; a clear error when it is missing or odd."""
    path = Path(root) / "data.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no data.yaml (is {root} a YOLO dataset root?)")
    try:
        meta = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not valid YAML ({str(e).splitlines()[0]})") from None
    names = meta.get("names")
    if isinstance(names, dict):
        names = [names[k] for k in sorted(names)]
    if not isinstance(names, list) or not names:
        raise ValueError(f"{path}: 'names' must list the class names")
    meta["names"] = [str(n) for n in names]
    return meta


def split_images(root: Path, split: str) -> list[Path]:
    """Image files of a split, sorted by name."""
    folder = Path(root) / "images" / split
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such split folder")
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)


def label_path(root: Path, split: str, image: Path) -> Path:
    return Path(root) / "labels" / split / f"{Path(image).stem}.txt"


def meta_path(root: Path, split: str) -> Path:
    """meta/<split>.json: the synthetic generator's truth beside a split (its parts, its scale,
    the settings it was drawn with); real datasets have none."""
    return Path(root) / "meta" / f"{split}.json"


def meta_of(image: Path) -> Path:
    """The meta file of an image laid out as <root>/images/<split>/<name>."""
    p = Path(image)
    return meta_path(p.parent.parent.parent, p.parent.name)


def read_labels(root: Path, split: str, image: Path, width: int, height: int,
                audit: Mapping[str, FrameAudit] | None = None,
                names: Sequence[str] = ()) -> list[Box]:
    """An image's labelled boxes; no label file is a background image (no boxes).

    A frame of `audit` (pickplace/data/audit.py, by `split/name`) has the audit's boxes instead,
    with their class names (ids from `names`, -1 for a name not in them), scaled to this size."""
    fa = audit.get(frame_key(split, Path(image).name)) if audit else None
    if fa is not None:
        sx, sy = width / fa.width, height / fa.height
        return [Box(list(names).index(b.label) if b.label in names else -1,
                    (b.bbox[0] * sx, b.bbox[1] * sy, b.bbox[2] * sx, b.bbox[3] * sy), b.label)
                for b in fa.boxes]
    lp = label_path(root, split, image)
    return parse_labels(lp.read_text(), width, height, str(lp)) if lp.is_file() else []


def data_yaml_text(names: list[str], splits: list[str], comment: str = "") -> str:
    """`data.yaml` for a dataset whose root is the folder holding it."""
    head = f"# {comment}\n" if comment else ""
    body = {
        "path": ".",
        **{s: f"images/{s}" for s in splits},
        "nc": len(names),
        "names": {i: n for i, n in enumerate(names)},
    }
    return head + yaml.safe_dump(body, sort_keys=False)


def class_pixel_boxes(root: Path, split: str, image: Path, width: int, height: int,
                      classes: Sequence[str], names: Sequence[str],
                      audit: Mapping[str, FrameAudit] | None = None
                      ) -> list[tuple[int, int, int, int]]:
    """An image's label boxes (the audit's, for a frame it lists) of `classes`, as whole pixels
    cut as in training (`pixel_box`): what `predict detector=labels` classifies."""
    return [pixel_box(b.bbox, width, height)
            for b in read_labels(root, split, image, width, height, audit, names)
            if b.class_name(names) in classes]
