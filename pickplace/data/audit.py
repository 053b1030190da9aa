"""The audit file: corrections to a dataset's labels, kept beside it rather than in it.

The studio (pickplace.studio) writes it; every data config reads it with `data.audit=FILE`, and
`python -m pickplace.data.bake` turns a dataset plus its audit into a plain YOLO copy. A read-only
dataset (../shared/data/partscounter) is corrected without touching it.

JSON, stable (sorted keys, indent 1) so a committed audit diffs well:

    {"version": 1,
     "frames": {"<split>/<image file name>": {
         "width": 1280, "height": 720,
         "boxes": [{"label": "CAP", "bbox": [xmin, ymin, w, h], "from": "label", "score": null,
                    "checked": true}],
         "exhaustive": ["CAP"], "rejected": [[xmin, ymin, w, h]],
         "who": "name", "when": "2026-12-19T00:40:00Z"}}}

An audited frame's `boxes` are its whole box list (they replace its label file's) and its
`exhaustive` the classes it boxes in full (they replace `data.exhaustive`'s rule for it).
A box is `checked` once a person confirmed it (the review queue no longer asks about it), and
`rejected` lists regions a person called junk (no part there: a proposal on one is not asked
again). Both are optional and default to unchecked / none.
"""

from __future__ import annotations

import fcntl
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pickplace.atomic import write_file

VERSION = 1
SOURCES = ("label", "proposal", "drawn")  # where a box came from: the label file, a model, a hand
REPO = Path(__file__).resolve().parents[2]
SLACK_PX = 1.0  # a box may stick out of the image this much (a drawn edge on the border)


@dataclass(frozen=True)
class AuditBox:
    """One box in image pixels `[xmin, ymin, w, h]`; `source` is the JSON's `from`."""

    label: str
    bbox: tuple[float, float, float, float]
    source: str = "drawn"
    score: float | None = None
    checked: bool = False  # a person confirmed it (label and box)


@dataclass(frozen=True)
class FrameAudit:
    """One frame's audited boxes and the classes it boxes in full."""

    width: int
    height: int
    boxes: tuple[AuditBox, ...]
    exhaustive: tuple[str, ...]
    rejected: tuple[tuple[float, float, float, float], ...] = ()  # junk regions, not parts
    who: str = ""
    when: str = ""


def frame_key(split: str, name: str) -> str:
    """The audit's key of a frame: `split/name`."""
    return f"{split}/{name}"


def resolve_audit(value: str | Path | None, key: str = "data.audit") -> Path | None:
    """The audit file a setting names (relative: to the working dir, then the repo, as dataset
    roots are), or None for null; FileNotFoundError when it is missing (a typo must not quietly
    mean the labels as shipped)."""
    if value is None:
        return None
    p = Path(str(value)).expanduser()
    if not p.is_absolute() and not p.exists() and (REPO / p).exists():
        p = REPO / p
    if not p.is_file():
        raise FileNotFoundError(f"{key}={value}: no such audit file")
    return p.resolve()


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _size(d: Mapping, key: str) -> int:
    v = d.get(key)
    if not (isinstance(v, int) and not isinstance(v, bool)) or v <= 0:
        raise ValueError(f"{key}={v!r}: expected a whole number of pixels > 0")
    return v


def _bbox(bbox: Any, where: str, width: int, height: int) -> tuple[float, float, float, float]:
    if not isinstance(bbox, list | tuple) or len(bbox) != 4 or not all(map(_number, bbox)):
        raise ValueError(f"{where}={bbox!r}: expected 4 finite numbers [xmin, ymin, w, h]")
    x, y, w, h = (float(v) for v in bbox)
    if w <= 0 or h <= 0:
        raise ValueError(f"{where}={bbox!r}: width and height must be > 0")
    if x < -SLACK_PX or y < -SLACK_PX or x + w > width + SLACK_PX or y + h > height + SLACK_PX:
        raise ValueError(f"{where}={bbox!r}: outside the {width}x{height} image")
    return x, y, w, h


def _box(b: Any, i: int, width: int, height: int) -> AuditBox:
    where = f"boxes[{i}]"
    if not isinstance(b, Mapping):
        raise ValueError(f"{where}: expected an object with label and bbox")
    for key in ("label", "bbox"):
        if key not in b:
            raise ValueError(f"{where}: missing key {key!r}")
    label = b["label"]
    if not isinstance(label, str) or not label.strip():
        raise ValueError(f"{where}.label={label!r}: expected a non-empty string")
    x, y, w, h = _bbox(b["bbox"], f"{where}.bbox", width, height)
    source = b.get("from", "drawn")
    if source not in SOURCES:
        raise ValueError(f"{where}.from={source!r}: choose one of {', '.join(SOURCES)}")
    score = b.get("score")
    if score is not None and not _number(score):
        raise ValueError(f"{where}.score={score!r}: expected a number or null")
    checked = b.get("checked", False)
    if not isinstance(checked, bool):
        raise ValueError(f"{where}.checked={checked!r}: expected true or false")
    return AuditBox(label, (x, y, w, h), source, None if score is None else float(score), checked)


def parse_frame(d: Mapping) -> FrameAudit:
    """A frame's entry as read from JSON; ValueError naming what is wrong."""
    if not isinstance(d, Mapping):
        raise ValueError(f"expected an object with width, height, boxes, exhaustive, got {d!r}")
    for key in ("width", "height", "boxes", "exhaustive"):
        if key not in d:
            raise ValueError(f"missing key {key!r}")
    width, height = _size(d, "width"), _size(d, "height")
    if not isinstance(d["boxes"], list):
        raise ValueError(f"boxes={d['boxes']!r}: expected a list of boxes")
    boxes = tuple(_box(b, i, width, height) for i, b in enumerate(d["boxes"]))
    ex = d["exhaustive"]
    if not isinstance(ex, list) or not all(isinstance(c, str) and c for c in ex):
        raise ValueError(f"exhaustive={ex!r}: expected a list of class names")
    rej = d.get("rejected", [])
    if not isinstance(rej, list):
        raise ValueError(f"rejected={rej!r}: expected a list of [xmin, ymin, w, h]")
    rejected = tuple(_bbox(r, f"rejected[{i}]", width, height) for i, r in enumerate(rej))
    who, when = d.get("who", ""), d.get("when", "")
    for key, v in (("who", who), ("when", when)):
        if not isinstance(v, str):
            raise ValueError(f"{key}={v!r}: expected a string")
    return FrameAudit(width, height, boxes, tuple(ex), rejected, who, when)


def frame_to_json(f: FrameAudit) -> dict:
    """A frame's entry as written to JSON (the inverse of `parse_frame`)."""
    return {
        "width": f.width,
        "height": f.height,
        "boxes": [{"label": b.label, "bbox": list(b.bbox), "from": b.source, "score": b.score,
                   "checked": b.checked} for b in f.boxes],
        "exhaustive": list(f.exhaustive),
        "rejected": [list(r) for r in f.rejected],
        "who": f.who,
        "when": f.when,
    }


def _load(path: Path) -> dict[str, Any]:
    """The file's raw `frames` mapping ({} when absent); ValueError naming the file."""
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a valid audit file ({e})") from None
    if not isinstance(doc, dict) or doc.get("version") != VERSION:
        got = doc.get("version") if isinstance(doc, dict) else doc
        raise ValueError(f"{path}: not an audit file of version {VERSION} (version {got!r})")
    frames = doc.get("frames", {})
    if not isinstance(frames, dict):
        raise ValueError(f"{path}: 'frames' must map split/name to a frame")
    return frames


def read_audit(path: str | Path) -> dict[str, FrameAudit]:
    """Every audited frame by `split/name`; {} when the file does not exist."""
    path = Path(path)
    out = {}
    for key, d in _load(path).items():
        try:
            out[key] = parse_frame(d)
        except ValueError as e:
            raise ValueError(f"{path}: frame {key}: {e}") from None
    return out


def _dump(frames: Mapping[str, Any]) -> bytes:
    doc = {"version": VERSION, "frames": dict(frames)}
    return (json.dumps(doc, sort_keys=True, indent=1) + "\n").encode()


def save_frame(path: str | Path, split: str, name: str, frame: FrameAudit) -> None:
    """Set one frame's entry, keeping every other: read, change, write under an exclusive lock.

    The lock (flock on `<file>.lock` beside it) makes two saves at once take turns, so neither
    loses the other's frame; the write is by rename, so a reader never sees a torn file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            frames = _load(path)
            frames[frame_key(split, name)] = frame_to_json(frame)
            write_file(path, _dump(frames))
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
