"""The dataset as the studio sees it: an index of its frames, each frame's boxes (the audit's where
the frame was corrected, else its label file's), the classes it boxes in full, and proposals.

Only frames in the index are ever read: it is built by listing `images/<split>/` and keeps no
file whose real path leaves the dataset root (a symlink out), so a name from a request that is
not in it (`..`, an absolute path, a file elsewhere) is simply not found.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from pickplace.data.audit import (
    FrameAudit,
    frame_key,
    frame_to_json,
    parse_frame,
    read_audit,
    save_frame,
)
from pickplace.data.exhaustive import exhaustive_classes
from pickplace.data.yolo import read_data_yaml, read_labels, split_images
from pickplace.vision.image import read_image

Proposer = Callable[[Any], list[dict]]  # a BGR frame -> [{"bbox", "label", "score"}]


class StudioData:
    """A YOLO dataset root, its audit file and a proposer; every method takes (split, name)."""

    def __init__(self, root: Path, audit: Path, exhaustive: Any = "all",
                 propose: Proposer | None = None):
        self.root, self.audit_path, self.propose = Path(root).resolve(), Path(audit), propose
        self.classes: list[str] = read_data_yaml(self.root)["names"]
        self.index: dict[tuple[str, str], Path] = {}
        folder = self.root / "images"
        for split in sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() \
                else []:
            for p in split_images(self.root, split):
                if p.resolve().is_relative_to(self.root):  # a symlink out is not ours to serve
                    self.index[(split, p.name)] = p
        names = [n for _, n in self.index]
        self.rule = exhaustive_classes(names, self.classes, exhaustive) if names else {}

    def path(self, split: str, name: str) -> Path | None:
        return self.index.get((split, name))

    def audit(self) -> dict[str, FrameAudit]:
        return read_audit(self.audit_path)

    def _name(self, box) -> str:
        return box.class_name(self.classes) or str(box.cls)

    def _label_counts(self, split: str, p: Path) -> Counter:
        # boxes per class need no image size: the label file read at a size of 1 x 1
        return Counter(self._name(b) for b in read_labels(self.root, split, p, 1, 1))

    def listing(self) -> list[dict]:
        """Every frame: split, name, boxes per class, whether it was reviewed (is in the audit)."""
        audit = self.audit()
        out = []
        for (split, name), p in self.index.items():
            a = audit.get(frame_key(split, name))
            counts = Counter(b.label for b in a.boxes) if a else self._label_counts(split, p)
            out.append({"split": split, "name": name, "boxes": dict(sorted(counts.items())),
                        "reviewed": a is not None,
                        "exhaustive": list(a.exhaustive if a else self.rule.get(name, ()))})
        return out

    def frame(self, split: str, name: str) -> dict | None:
        """One frame: its size, boxes in pixels, the classes it boxes in full, proposals."""
        p = self.path(split, name)
        if p is None:
            return None
        bgr = read_image(p)
        h, w = bgr.shape[:2]
        a = self.audit().get(frame_key(split, name))
        if a is not None:
            boxes = frame_to_json(a)["boxes"]
            full = list(a.exhaustive)
        else:
            boxes = [{"label": self._name(b), "bbox": [round(v, 3) for v in b.bbox],
                      "from": "label", "score": None}
                     for b in read_labels(self.root, split, p, w, h)]
            full = list(self.rule.get(name, ()))
        return {"split": split, "name": name, "width": w, "height": h, "boxes": boxes,
                "exhaustive": full, "reviewed": a is not None,
                "proposals": self.propose(bgr) if self.propose else []}

    def save(self, split: str, name: str, body: Mapping) -> FrameAudit:
        """Validate a PUT body against the frame and write it to the audit; ValueError (nothing
        written) when it is malformed."""
        p = self.path(split, name)
        if p is None:
            raise KeyError(name)
        if not isinstance(body, Mapping):
            raise ValueError("expected a JSON object with 'boxes' and 'exhaustive'")
        h, w = read_image(p).shape[:2]
        extra = set(body) - {"boxes", "exhaustive", "who"}
        if extra:
            raise ValueError(f"unknown field(s): {', '.join(sorted(extra))}")
        frame = parse_frame({"width": w, "height": h, "boxes": body.get("boxes"),
                             "exhaustive": body.get("exhaustive"), "who": body.get("who") or "",
                             "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
        unknown = sorted({c for c in frame.exhaustive} - set(self.classes))
        if unknown:
            raise ValueError(f"exhaustive: {unknown[0]!r} is not a class of {self.root.name}")
        save_frame(self.audit_path, split, name, frame)
        return frame


def extractor_proposals(extractor) -> Proposer:
    """Unlabelled boxes from an extractor (`pickplace.vision.extractors`), for a dataset with no
    model yet: each blob is a proposal of no class."""

    def propose(bgr) -> list[dict]:
        return [{"bbox": [int(v) for v in b.bbox], "label": None, "score": None}
                for b in extractor(bgr)]

    return propose


def counts_by_class(frames: Sequence[Mapping]) -> dict[str, int]:
    """Boxes per class over a listing (the frames page's header)."""
    c: Counter = Counter()
    for f in frames:
        c.update(f["boxes"])
    return dict(sorted(c.items()))
