"""Where the studio's proposals come from: a file of them, an export, or the robust extractor.

A proposal is `{"bbox": [xmin, ymin, w, h] px, "label": class | OTHER | null, "score": float |
null, "probs": {class: p}}` (probs optional). Three sources, first match wins:

- `studio.proposals=FILE`: proposals made elsewhere, read once. Either predict's detections JSONL
  (`{"image", "detections"}` per line) or train's `cv_outputs.jsonl` (`{"image", "crops"}`: each
  crop's out-of-fold outputs, from a model that never trained on its capture run), by image name;
- `weights=DIR`: an export run on each frame as predict runs it (a heatnet export, or an extractor
  + classifier export; its reject's OTHER kept, with every class's output);
- neither: the configured extractor's blobs, with no class.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pickplace.detections import OTHER

Proposer = Callable[[Any], list[dict]]  # a BGR frame -> proposals


def extractor_proposals(extractor) -> Proposer:
    """Unlabelled boxes from an extractor (`pickplace.vision.extractors`): each blob a proposal
    of no class."""

    def propose(bgr) -> list[dict]:
        return [{"bbox": [int(v) for v in b.bbox], "label": None, "score": None}
                for b in extractor(bgr)]

    return propose


def export_proposals(predictor) -> Proposer:
    """An export's detections (`pickplace.runtime`'s predictors) as proposals."""

    def propose(bgr) -> list[dict]:
        return [{"bbox": d["bbox"], "label": d["label"], "score": d["score"],
                 **({"probs": d["probs"]} if d.get("probs") else {})}
                for d in predictor.frame(bgr)]

    return propose


def _from_crop(c: dict, where: str) -> dict:
    probs = c.get("cv")
    if not isinstance(probs, dict) or not probs or "bbox" not in c:
        raise ValueError(f"{where}: a crop needs bbox and cv {{class: p}}")
    label, score = max(probs.items(), key=lambda kv: kv[1])
    return {"bbox": [int(v) for v in c["bbox"]], "label": label, "score": float(score),
            "probs": {k: float(v) for k, v in probs.items()}}


def _from_detection(d: dict, where: str) -> dict:
    if "bbox" not in d:
        raise ValueError(f"{where}: a detection needs bbox")
    out = {"bbox": [int(v) for v in d["bbox"]], "label": d.get("label"), "score": d.get("score")}
    if d.get("probs"):
        out["probs"] = {k: float(v) for k, v in d["probs"].items()}
    elif out["label"] == OTHER:
        out["score"] = None  # OTHER's score is the best class's: without probs it says nothing
    return out


def read_proposals(path: str | Path) -> dict[str, list[dict]]:
    """A proposals file by image name; ValueError naming the file and line when malformed."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"studio.proposals={path}: no such file")
    out: dict[str, list[dict]] = {}
    for n, line in enumerate(p.read_text().splitlines(), 1):
        if not line.strip():
            continue
        where = f"studio.proposals={path} line {n}"
        try:
            rec = json.loads(line)
            name = Path(rec["image"]).name
            if "crops" in rec:
                got = [_from_crop(c, where) for c in rec["crops"]]
            else:
                got = [_from_detection(d, where) for d in rec["detections"]]
        except (json.JSONDecodeError, KeyError, TypeError, AttributeError) as e:
            raise ValueError(f"{where}: not a detections or cv_outputs line ({e})") from None
        out.setdefault(name, []).extend(got)
    return out
