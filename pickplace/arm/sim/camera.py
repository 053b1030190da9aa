"""The simulated arm's camera: a synthetic scene re-rendered without the parts the arm took away.

A real cell looks again after sorting; a part that two touching neighbours hid stands alone then.
For a synthetic scene the sim can do the same: `meta/<split>.json` records every generator
setting, so the scene is rendered again from its seed with only the parts still on the table,
lit, shadowed, degraded and JPEG-compressed exactly as the original frame.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

from pickplace.data.synth.generate import config_from_dict, render_scene, scene_seeds


class Camera:
    """Re-renders one synthetic scene image; `None` from `for_image` when it cannot."""

    def __init__(self, image: Path, meta: dict, index: int):
        self.image, self.index = image, index
        self.cfg = config_from_dict(meta["config"])
        self.counts, self.seeds = scene_seeds(self.cfg)
        self.n_objects = len(meta["images"][index]["objects"])

    @classmethod
    def for_image(cls, image: str | Path) -> Camera | None:
        p = Path(image)
        meta_path = p.parent.parent.parent / "meta" / f"{p.parent.name}.json"
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, json.JSONDecodeError):
            return None
        if "config" not in meta or meta.get("split") != "scenes":
            return None  # a dataset written before scenes could be re-rendered, or not scenes
        files = [im.get("file") for im in meta.get("images", [])]
        i = files.index(p.name) if p.name in files else -1
        if p.name != f"scene_{i:03d}.jpg":  # the generator names scene i so; anything else is not
            return None
        return cls(p, meta, i)

    def capture(self, keep: list[int]) -> np.ndarray:
        """The scene with only the parts `keep` (indices into its objects), as a decoded JPEG."""
        i = self.index
        _, img, _, q = render_scene(self.cfg, i, self.counts[i], self.seeds[i], keep)
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
        if not ok:
            raise RuntimeError(f"JPEG encoding failed for {self.image}")
        return cv2.imdecode(buf, cv2.IMREAD_COLOR)


def still_in_place(state: Mapping, scene: Mapping, prefix: str) -> tuple[list[int], list[str]]:
    """(indices of the scene's objects still where they started, ids moved elsewhere on the table).

    `scene` is the sim's starting scene file (ids "<prefix>#<k>" with their xyz). A part dropped
    on the table away from a bin cannot be re-rendered where it now lies: the caller stops.
    """
    start = {o["id"]: o["xyz"] for o in scene.get("objects", [])}
    keep, moved = [], []
    for o in state.get("objects", []):
        oid = str(o.get("id", ""))
        if o.get("where") != "table" or not oid.startswith(f"{prefix}#"):
            continue
        if oid in start and math.dist(o["xyz"][:2], start[oid][:2]) > 1e-6:
            moved.append(oid)
        else:
            keep.append(int(oid.rsplit("#", 1)[1]))
    return sorted(keep), moved

