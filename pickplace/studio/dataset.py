"""The dataset as the studio sees it: an index of its frames, each frame's boxes (the audit's where
the frame was corrected, else its label file's), the classes it boxes in full, and proposals.

Only frames in the index are ever read: it is built by listing `images/<split>/` and keeps no
file whose real path leaves the dataset root (a symlink out), so a name from a request that is
not in it (`..`, an absolute path, a file elsewhere) is simply not found.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from pickplace.data.audit import (
    AuditBox,
    FrameAudit,
    frame_key,
    frame_to_json,
    parse_frame,
    read_audit,
    save_frame,
)
from pickplace.data.exhaustive import exhaustive_classes
from pickplace.data.yolo import read_data_yaml, read_labels, split_images
from pickplace.studio import review
from pickplace.studio.proposals import Proposer
from pickplace.vision.image import read_image


@dataclass(frozen=True)
class ReviewRule:
    """When a proposal and a box disagree (configs/studio.yaml `studio.review`)."""

    confidence: float  # a proposal at least this sure of its class is "confident"
    support: float  # a box whose class no proposal on it gives this much is unsupported
    iou: float  # boxes overlapping this much (or either centre inside the other) are one part


class StudioData:
    """A YOLO dataset root, its audit file and proposals; every method takes (split, name).

    Proposals come from `fixed` (a proposals file, by image name) where it has the frame, else
    from `propose` run on the frame once and kept in memory."""

    def __init__(self, root: Path, audit: Path, exhaustive, propose: Proposer | None,
                 rule: ReviewRule, fixed: Mapping[str, list[dict]] | None = None):
        self.root, self.audit_path, self.propose = Path(root).resolve(), Path(audit), propose
        self.rule_review, self.fixed = rule, dict(fixed or {})
        self.classes: list[str] = read_data_yaml(self.root)["names"]
        self.index: dict[tuple[str, str], Path] = {}
        folder = self.root / "images"
        for split in sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() \
                else []:
            for p in split_images(self.root, split):
                if p.resolve().is_relative_to(self.root):  # a symlink out is not ours to serve
                    self.index[(split, p.name)] = p
        names = [n for _, n in self.index]
        self._exhaustive = exhaustive
        self.rule = exhaustive_classes(names, self.classes, exhaustive) if names else {}
        self._sizes: dict[tuple[str, str], tuple[int, int]] = {}
        self._proposed: dict[tuple[str, str], list[dict]] = {}
        self._lock = threading.Lock()

    def path(self, split: str, name: str) -> Path | None:
        return self.index.get((split, name))

    def add(self, split: str, path: Path) -> None:
        """A frame written into `images/<split>/` while the studio runs (Capture): indexed, so
        it is listed, served and reviewed like the rest."""
        p = Path(path)
        if p.resolve().is_relative_to(self.root):
            self.index[(split, p.name)] = p
            self.rule.update(exhaustive_classes([p.name], self.classes, self._exhaustive))

    def audit(self) -> dict[str, FrameAudit]:
        return read_audit(self.audit_path)

    def _name(self, box) -> str:
        return box.class_name(self.classes) or str(box.cls)

    def _label_counts(self, split: str, p: Path) -> Counter:
        # boxes per class need no image size: the label file read at a size of 1 x 1
        return Counter(self._name(b) for b in read_labels(self.root, split, p, 1, 1))

    def size(self, split: str, name: str) -> tuple[int, int]:
        """(width, height), read once."""
        key = (split, name)
        if key not in self._sizes:
            h, w = read_image(self.index[key]).shape[:2]
            self._sizes[key] = (w, h)
        return self._sizes[key]

    def proposals(self, split: str, name: str, bgr=None) -> list[dict]:
        """The frame's proposals: the file's, or the proposer's (run once, then kept)."""
        if name in self.fixed:
            return self.fixed[name]
        key = (split, name)
        with self._lock:
            if key in self._proposed:
                return self._proposed[key]
        if self.propose is None:
            return []
        if bgr is None:
            bgr = read_image(self.index[key])
        self._sizes[key] = (bgr.shape[1], bgr.shape[0])
        got = self.propose(bgr)
        with self._lock:
            self._proposed[key] = got
        return got

    def proposed(self) -> int:
        """How many frames have their proposals now (all of them with a file)."""
        return sum(self.known(s, n) for s, n in list(self.index))

    def known(self, split: str, name: str) -> bool:
        """Whether the frame's proposals are known (a frame with none cannot disagree)."""
        return name in self.fixed or (split, name) in self._proposed

    def warm(self, stop: threading.Event | None = None) -> None:
        """Propose every frame (a background thread at start, so the queue fills while the
        person works)."""
        for split, name in list(self.index):
            if stop is not None and stop.is_set():
                return
            self.proposals(split, name)

    def state(self, split: str, name: str, audit: Mapping[str, FrameAudit] | None = None
              ) -> FrameAudit:
        """The frame as it stands: its audit entry, else its label file under the dataset's
        exhaustive rule."""
        audit = self.audit() if audit is None else audit
        a = audit.get(frame_key(split, name))
        if a is not None:
            return a
        w, h = self.size(split, name)
        boxes = tuple(AuditBox(self._name(b), tuple(round(v, 3) for v in b.bbox), "label")
                      for b in read_labels(self.root, split, self.index[(split, name)], w, h))
        return FrameAudit(w, h, boxes, tuple(self.rule.get(name, ())))

    def items(self, split: str, name: str, state: FrameAudit | None = None) -> list[dict]:
        """The frame's review items, worst first, each with its `id` and `frame`."""
        if not self.known(split, name):
            return []
        st = state or self.state(split, name)
        r = self.rule_review
        got = review.items(st, self.proposals(split, name), self.classes, r.confidence,
                           r.support, r.iou)
        key = frame_key(split, name)
        for it in got:
            x, y, w, h = it["bbox"]
            it.update(frame=key, split=split, name=name,
                      id=f"{key}#{it['kind']}:{x:.0f},{y:.0f},{w:.0f},{h:.0f}")
        return got

    def listing(self) -> list[dict]:
        """Every frame: split, name, boxes per class, whether it was reviewed (is in the audit),
        and its open review items where its proposals are known (null before)."""
        audit = self.audit()
        out = []
        for (split, name), p in list(self.index.items()):  # Capture may add frames meanwhile
            a = audit.get(frame_key(split, name))
            known = self.known(split, name)
            # A frame with proposals has its size: its state (one label read) gives both.
            st = self.state(split, name, audit) if known else None
            counts = Counter(b.label for b in st.boxes) if st else (
                Counter(b.label for b in a.boxes) if a else self._label_counts(split, p))
            out.append({"split": split, "name": name, "boxes": dict(sorted(counts.items())),
                        "reviewed": a is not None,
                        "exhaustive": list(a.exhaustive if a else self.rule.get(name, ())),
                        "open": len(self.items(split, name, st)) if known else None})
        return out

    def queue(self) -> dict:
        """Every open item of the dataset, worst first (`GET /api/review`)."""
        audit = self.audit()
        found = []
        for split, name in list(self.index):
            if self.known(split, name):
                found += self.items(split, name, self.state(split, name, audit))
        found.sort(key=lambda it: -it["severity"])
        return {"items": found, "left": len(found), "frames": len(self.index),
                "proposed": self.proposed(), "complete": self.propose is None or
                self.proposed() == len(self.index),
                "by_kind": dict(sorted(Counter(it["kind"] for it in found).items()))}

    def decide(self, body: Mapping) -> dict:
        """A person's decision on one item (`POST /api/review`); ValueError when malformed,
        LookupError when the item is no longer open."""
        if not isinstance(body, Mapping) or not isinstance(body.get("id"), str):
            raise ValueError("expected a JSON object with id, decision and (for add) label")
        extra = set(body) - {"id", "decision", "label", "who"}
        if extra:
            raise ValueError(f"unknown field(s): {', '.join(sorted(extra))}")
        key = body["id"].split("#", 1)[0]
        split, _, name = key.partition("/")
        if self.path(split, name) is None:
            raise LookupError(f"no frame {key}")
        label = body.get("label")
        if label is not None and label not in self.classes:
            raise ValueError(f"label={label!r}: not a class of {self.root.name} "
                             f"({', '.join(self.classes)})")
        st = self.state(split, name)
        item = next((it for it in self.items(split, name, st) if it["id"] == body["id"]), None)
        if item is None:
            raise LookupError(f"{body['id']}: not an open item (decided already?)")
        new = review.decide(st, item, str(body.get("decision")), label)
        if new is not None:
            new = replace(new, who=str(body.get("who") or ""), when=_now())
            save_frame(self.audit_path, split, name, new)
        return {"decided": body["id"], "decision": body.get("decision"),
                "left": len(self.items(split, name))}

    def frame(self, split: str, name: str) -> dict | None:
        """One frame: its size, boxes in pixels, the classes it boxes in full, its junk regions,
        proposals and open review items."""
        p = self.path(split, name)
        if p is None:
            return None
        bgr = read_image(p)
        self._sizes[(split, name)] = (bgr.shape[1], bgr.shape[0])
        st = self.state(split, name)
        self.proposals(split, name, bgr)
        d = frame_to_json(st)
        return {"split": split, "name": name, **d, "boxes": d["boxes"],
                "reviewed": frame_key(split, name) in self.audit(),
                "proposals": self.proposals(split, name), "items": self.items(split, name, st)}

    def save(self, split: str, name: str, body: Mapping) -> FrameAudit:
        """Validate a PUT body against the frame and write it to the audit; ValueError (nothing
        written) when it is malformed."""
        p = self.path(split, name)
        if p is None:
            raise KeyError(name)
        if not isinstance(body, Mapping):
            raise ValueError("expected a JSON object with 'boxes' and 'exhaustive'")
        w, h = self.size(split, name)
        extra = set(body) - {"boxes", "exhaustive", "rejected", "who"}
        if extra:
            raise ValueError(f"unknown field(s): {', '.join(sorted(extra))}")
        frame = parse_frame({"width": w, "height": h, "boxes": body.get("boxes"),
                             "exhaustive": body.get("exhaustive"),
                             "rejected": body.get("rejected") or [],
                             "who": body.get("who") or "", "when": _now()})
        unknown = sorted({c for c in frame.exhaustive} - set(self.classes))
        if unknown:
            raise ValueError(f"exhaustive: {unknown[0]!r} is not a class of {self.root.name}")
        save_frame(self.audit_path, split, name, frame)
        return frame


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def counts_by_class(frames: Sequence[Mapping]) -> dict[str, int]:
    """Boxes per class over a listing (the frames page's header)."""
    c: Counter = Counter()
    for f in frames:
        c.update(f["boxes"])
    return dict(sorted(c.items()))
