"""The detections JSONL contract (design.md), shared by extract, predict, evaluate and deploy.

One line per image: `{"image": str, "width": int, "height": int, "detections": [{"label": str|null,
"score": float|null, "bbox": [xmin, ymin, w, h], "center_px": [x, y], "center_cm": [x, y],
"angle_deg": float, "probs": {class: float}}]}`, in pixels of the image as given. `label` and
`score` are null until a classifier has run; `label` is `OTHER` when the classifier rejects the
detection as neither class (its `score` is then its largest output), and `probs` (optional) holds
every class's output, which the evaluation's precision-recall curves are drawn from.

`angle_deg` is the body's long-axis angle in degrees in [0, 180), in image pixels from the +x axis
(right) towards +y (down), i.e. clockwise on screen: the synthetic generator's meta `angle_deg`.
Extractors give the blob's `cv2.minAreaRect` long side (`vision.geometry.long_axis_deg`), boxes
without a mask (label boxes) 0 when w >= h else 90; a square or round body gives whatever
minAreaRect gives. Files from before it have no `angle_deg` and stay readable.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pickplace.atomic import write_file

OTHER = "OTHER"  # the reject label: found, but neither class; a robot leaves it on the table
COLOURS = {"CAP": (40, 40, 220), "RES": (200, 110, 20), OTHER: (150, 150, 150), None: (0, 160, 0)}
# Any other class (data.classes=[CAP,RES,DIODE]): one of these by a hash of its name, the same
# colour in every picture and run (BGR; studio.js keeps its own palette for the pages).
PALETTE = ((71, 160, 67), (0, 140, 251), (170, 36, 142), (193, 172, 0), (51, 202, 192),
           (65, 76, 109), (96, 27, 216), (171, 73, 57), (123, 137, 0))


def colour_of(label: str | None) -> tuple[int, int, int]:
    """A label's drawing colour (BGR): CAP red, RES blue, OTHER grey, the rest by name."""
    if label in COLOURS:
        return COLOURS[label]
    return PALETTE[zlib.crc32(str(label).encode()) % len(PALETTE)]


def detection(bbox, center_px, center_cm, label: str | None = None, score: float | None = None,
              probs: dict[str, float] | None = None, angle_deg: float | None = None):
    """One detection as the contract spells it (plain floats/ints, JSON-ready); `angle_deg`
    (left out when None) is put in [0, 180) and rounded to 3 decimals."""
    d = {
        "label": label,
        "score": None if score is None else round(float(score), 6),
        "bbox": [int(v) for v in bbox],
        "center_px": [round(float(v), 3) for v in center_px],
        "center_cm": [round(float(v), 4) for v in center_cm],
    }
    if angle_deg is not None:
        d["angle_deg"] = round(float(angle_deg) % 180.0, 3) % 180.0  # 179.9996 -> 0.0
    if probs is not None:
        d["probs"] = {k: round(float(v), 6) for k, v in probs.items()}
    return d


def write_jsonl(path: str | Path, records: Iterable[dict[str, Any]]) -> Path:
    """Write records one per line to a temp file beside `path`, then rename it into place."""

    def lines(f) -> None:
        for r in records:
            f.write((json.dumps(r) + "\n").encode())

    return write_file(path, lines)


def _check(rec: Any, where: str) -> dict:
    if not isinstance(rec, dict) or not isinstance(rec.get("image"), str):
        raise ValueError(f"{where}: expected an object with an 'image' string")
    for k in ("width", "height"):
        if not isinstance(rec.get(k), int) or rec[k] <= 0:
            raise ValueError(f"{where}: '{k}' must be a positive integer")
    dets = rec.get("detections")
    if not isinstance(dets, list):
        raise ValueError(f"{where}: 'detections' must be a list")
    for j, d in enumerate(dets):
        ok = isinstance(d, dict) and all(
            isinstance(d.get(k), list)
            and len(d[k]) == n
            and all(isinstance(v, int | float) for v in d[k])
            for k, n in (("bbox", 4), ("center_px", 2), ("center_cm", 2))
        )
        ok = ok and (d.get("label") is None or isinstance(d["label"], str))
        ok = ok and (d.get("score") is None or isinstance(d["score"], int | float))
        pr = d.get("probs") if isinstance(d, dict) else None
        ok = ok and (pr is None or (isinstance(pr, dict) and all(
            isinstance(v, int | float) for v in pr.values())))
        if not ok:
            raise ValueError(f"{where}: detection {j} does not follow the contract")
        a = d.get("angle_deg")
        if "angle_deg" in d and (isinstance(a, bool) or not isinstance(a, int | float)):
            raise ValueError(f"{where}: detection {j}: 'angle_deg' must be a number "
                             f"(degrees in [0, 180)), got {repr(a)[:40]}")
    return rec


def read_jsonl(path: str | Path) -> list[dict]:
    """Read and validate a detections file; a malformed line raises ValueError naming it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such detections file")
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{n}: not JSON ({e.msg})") from None
        out.append(_check(rec, f"{path}:{n}"))
    return out


def draw(bgr: np.ndarray, dets: list[dict]) -> np.ndarray:
    """A copy of the image with boxes, labels, scores and centres in cm; rejected (`OTHER`)
    detections as thin grey boxes without text, drawn first so that the picks stay readable."""
    out = bgr.copy()
    thick = max(1, round(max(out.shape[:2]) / 800))
    for d in sorted(dets, key=lambda d: d.get("label") != OTHER):
        x, y, w, h = d["bbox"]
        if d.get("label") == OTHER:
            cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), COLOURS[OTHER], 1, cv2.LINE_AA)
            continue
        col = colour_of(d.get("label"))
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), col, thick, cv2.LINE_AA)
        cx, cy = d["center_px"]
        cv2.drawMarker(out, (round(cx), round(cy)), col, cv2.MARKER_CROSS, 6, 1)
        text = f"{d['center_cm'][0]:.1f},{d['center_cm'][1]:.1f}cm"
        if d.get("label"):
            text = (
                f"{d['label']} {d['score']:.2f} " + text
                if d.get("score") is not None
                else f"{d['label']} " + text
            )
        cv2.putText(
            out,
            text,
            (x, max(y - 3, 8)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35 * thick,
            col,
            thick,
            cv2.LINE_AA,
        )
    return out
