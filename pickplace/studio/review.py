"""The review queue: where a frame's boxes and a model's proposals disagree, and one decision each.

Pure functions over a frame's state (its boxes, the classes it boxes in full, its junk regions)
and its proposals (`{"bbox", "label", "score", "probs"?}` in pixels). Three kinds of item:

- `missing`: a confident proposal of class K on no box, on a frame that claims to box every K
  (the label file missed a part, or the model calls junk a part);
- `conflict`: a box of class J where a proposal confidently says K != J;
- `unsupported`: a box of class J no proposal supports (a wrong box, or a part the model misses).

`severity` orders the queue worst first: the proposal's score for `missing` and `conflict`, one
minus the best support for `unsupported`. A box a person `checked`, or a region they `rejected`,
is never asked about again.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from pickplace.data.audit import AuditBox, FrameAudit
from pickplace.detections import OTHER

DECISIONS = ("add", "junk", "other", "skip")  # add as class K / it is junk / it is OTHER / skip


def iou(a: Sequence[float], b: Sequence[float]) -> float:
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    ix = max(0.0, min(ax + aw, bx + bw) - max(ax, bx))
    iy = max(0.0, min(ay + ah, by + bh) - max(ay, by))
    inter = ix * iy
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


def _centre_in(a: Sequence[float], b: Sequence[float]) -> bool:
    cx, cy = a[0] + a[2] / 2, a[1] + a[3] / 2
    return b[0] <= cx <= b[0] + b[2] and b[1] <= cy <= b[1] + b[3]


def same_part(a: Sequence[float], b: Sequence[float], min_iou: float) -> bool:
    """Two boxes on one part: they overlap by `min_iou`, or either's centre lies in the other
    (label boxes are drawn loose, blobs tight: their IoU alone is often low)."""
    return iou(a, b) >= min_iou or _centre_in(a, b) or _centre_in(b, a)


def same_parts(a: Sequence, b: Sequence, min_iou: float) -> np.ndarray:
    """`same_part` of every box of `a` with every box of `b`, as an (len(a), len(b)) bool array
    (one numpy pass: a frame's ~30 proposals against its boxes, 200 frames on every listing)."""
    A = np.asarray(a, np.float64).reshape(-1, 1, 4)
    B = np.asarray(b, np.float64).reshape(1, -1, 4)
    ax0, ay0, aw, ah = (A[..., k] for k in range(4))
    bx0, by0, bw, bh = (B[..., k] for k in range(4))
    ix = np.clip(np.minimum(ax0 + aw, bx0 + bw) - np.maximum(ax0, bx0), 0, None)
    iy = np.clip(np.minimum(ay0 + ah, by0 + bh) - np.maximum(ay0, by0), 0, None)
    inter = ix * iy
    union = aw * ah + bw * bh - inter
    over = np.where(union > 0, inter / np.where(union > 0, union, 1), 0) >= min_iou
    acx, acy, bcx, bcy = ax0 + aw / 2, ay0 + ah / 2, bx0 + bw / 2, by0 + bh / 2
    a_in_b = (bx0 <= acx) & (acx <= bx0 + bw) & (by0 <= acy) & (acy <= by0 + bh)
    b_in_a = (ax0 <= bcx) & (bcx <= ax0 + aw) & (ay0 <= bcy) & (bcy <= ay0 + ah)
    return over | a_in_b | b_in_a


def class_scores(p: Mapping) -> dict[str, float]:
    """A proposal's score per class: its `probs`, else its one label's score; {} when it has
    no class (the extractor's blobs)."""
    if p.get("probs"):
        return {k: float(v) for k, v in p["probs"].items()}
    if p.get("label") not in (None, OTHER) and p.get("score") is not None:
        return {p["label"]: float(p["score"])}
    return {}


def _best(scores: Mapping[str, float], classes: Sequence[str]) -> tuple[str | None, float]:
    known = [(v, k) for k, v in scores.items() if k in classes]
    if not known:
        return None, 0.0
    v, k = max(known)
    return k, v


def items(frame: FrameAudit, proposals: Sequence[Mapping], classes: Sequence[str],
          confidence: float, support: float, min_iou: float) -> list[dict]:
    """The frame's disagreements (`kind`, `bbox`, `label`, `score`, `severity`, and `box` /
    `proposal`: indices into the frame's boxes / the proposals), worst first."""
    out: list[dict] = []
    scored = [class_scores(p) for p in proposals]
    pb = [p["bbox"] for p in proposals]
    on_box = same_parts(pb, [b.bbox for b in frame.boxes], min_iou)  # (proposals, boxes)
    on_junk = same_parts(pb, frame.rejected, min_iou).any(axis=1)
    for j, b in enumerate(frame.boxes):
        if b.checked or b.label not in classes:
            continue
        near = np.nonzero(on_box[:, j])[0].tolist()
        if any(scored[i] for i in near):  # a model with classes had a say here
            sup = max(scored[i].get(b.label, 0.0) for i in near)
            k, v = max((_best(scored[i], classes) for i in near), key=lambda kv: kv[1])
            if k is not None and k != b.label and v >= confidence:
                out.append({"kind": "conflict", "bbox": list(b.bbox), "label": k,
                            "box_label": b.label, "score": v, "severity": v, "box": j})
                continue
        else:  # blobs with no class support any box they lie on
            sup = 1.0 if near else 0.0
        if sup < support:
            out.append({"kind": "unsupported", "bbox": list(b.bbox), "label": b.label,
                        "score": sup, "severity": 1.0 - sup, "box": j})
    for i, p in enumerate(proposals):
        if p.get("label") == OTHER and frame.exhaustive and p.get("score") is not None:
            # the model says a part of neither class (heatnet's OTHER channel): its class probs
            # would show a doubtful CAP, so the reviewer would not see what the model said
            k, v = OTHER, float(p["score"])
        else:
            k, v = _best(scored[i], [c for c in classes if c in frame.exhaustive])
        if k is None or v < confidence:
            continue
        if on_box[i].any() or on_junk[i]:
            continue
        out.append({"kind": "missing", "bbox": [float(x) for x in p["bbox"]], "label": k,
                    "score": v, "severity": v, "proposal": i})
    out = _one_per_part(out, min_iou)
    return sorted(out, key=lambda it: -it["severity"])


def _one_per_part(found: list[dict], min_iou: float) -> list[dict]:
    """Two proposals on one unboxed part (a blob and a label-sized crop of it) are one item:
    the more confident one."""
    keep: list[dict] = []
    for it in sorted(found, key=lambda it: -it["severity"]):
        if it["kind"] == "missing" and any(
                k["kind"] == "missing" and same_part(k["bbox"], it["bbox"], min_iou)
                for k in keep):
            continue
        keep.append(it)
    return keep


def decide(frame: FrameAudit, item: Mapping, decision: str, label: str | None = None
           ) -> FrameAudit | None:
    """The frame after a person's decision on one item (None for `skip`: nothing changes).

    add: the part is class `label` (default: the item's): a missing part gets a box, a box is
    kept (relabelled) and checked. junk: no part there: a box is removed, a region rejected.
    other: a part of neither class: an `OTHER` box, checked.
    """
    if decision not in DECISIONS:
        raise ValueError(f"decision={decision!r}: choose one of {', '.join(DECISIONS)}")
    if decision == "skip":
        return None
    cls = OTHER if decision == "other" else (label or item["label"])
    boxes = list(frame.boxes)
    rejected = list(frame.rejected)
    bbox = tuple(float(v) for v in item["bbox"])
    if "box" in item:  # a box of the frame: keep it as cls, or drop it
        j = int(item["box"])
        if decision == "junk":
            rejected.append(boxes.pop(j).bbox)
        else:
            boxes[j] = replace(boxes[j], label=cls, checked=True)
    elif decision == "junk":
        rejected.append(bbox)
    else:
        boxes.append(AuditBox(cls, bbox, "proposal", item.get("score"), True))
    return replace(frame, boxes=tuple(boxes), rejected=tuple(rejected))
