"""The simulated arm's camera: a synthetic scene re-rendered without the parts the arm took away.

A real cell looks again after sorting; a part that two touching neighbours hid stands alone then.
For a synthetic scene the sim can do the same: `meta/<split>.json` records every generator
setting, so the scene is rendered again from its seed with only the parts still on the table,
lit, shadowed, degraded and JPEG-compressed exactly as the original frame. In the physics world
parts move (pushed, rolled, dropped beside a bin): `capture_at` draws each where it now lies,
its centre and its body's yaw brought back from the arm frame into the image.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

from pickplace.data.synth.generate import (
    config_from_dict,
    draw_scene,
    render_scene,
    scene_layout,
    scene_seeds,
    size_px,
)
from pickplace.data.yolo import meta_of


class Camera:
    """Re-renders one synthetic scene image; `None` from `for_image` when it cannot."""

    def __init__(self, image: Path, meta: dict, index: int):
        self.image, self.index = image, index
        self.cfg = config_from_dict(meta["config"])
        self.counts, self.seeds = scene_seeds(self.cfg)
        self.n_objects = len(meta["images"][index]["objects"])
        self.centers = [o["center_cm"] for o in meta["images"][index]["objects"]]

    @classmethod
    def for_image(cls, image: str | Path) -> Camera | None:
        p = Path(image)
        try:
            meta = json.loads(meta_of(p).read_text())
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
        return self._jpeg(img, q)

    def layout(self):
        """The scene's parts where the generator laid them out (nothing drawn)."""
        return scene_layout(self.cfg, self.counts[self.index], self.seeds[self.index])

    def capture_at(self, poses: Mapping[int, tuple[float, float, float]]) -> np.ndarray | None:
        """The scene with only the parts in `poses` ({index: (x_cm, y_cm, angle_deg)}), each
        drawn there; None for a look the generator lays out by other code (look=tray)."""
        if self.cfg.tray:
            return None
        i, s = self.index, self.cfg.look.px_per_cm
        lay = self.layout()
        parts = list(lay.parts)
        for k, (x, y, ang) in poses.items():
            parts[k] = dataclasses.replace(parts[k], cx=x * s, cy=y * s, angle=math.radians(ang))
        w, h = size_px(self.cfg.workspace_cm, s)
        # a part pushed off the workspace is out of the picture (it stays on the table): its
        # centre outside the frame, since one just over the edge may have leads in view and not
        # a pixel of body, which the generator never draws
        seen = sorted(k for k in poses if 0 <= parts[k].cx < w and 0 <= parts[k].cy < h)
        _, img, _, q = draw_scene(self.cfg, i, lay._replace(parts=parts), seen)
        return self._jpeg(img, q)

    def _jpeg(self, img: np.ndarray, q: int) -> np.ndarray:
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
        if not ok:
            raise RuntimeError(f"JPEG encoding failed for {self.image}")
        return cv2.imdecode(buf, cv2.IMREAD_COLOR)


def index(oid: str) -> int:
    """The scene's object index in a sim id "<prefix>#<k>"."""
    return int(oid.rsplit("#", 1)[1])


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
            keep.append(index(oid))
    return sorted(keep), moved


def poses_in_image(state: Mapping, scene: Mapping, prefix: str,
                   centers: list) -> dict[int, tuple[float, float, float]]:
    """{index: (x_cm, y_cm, angle_deg)} of the scene's parts still on the table (physics world).

    The arm-frame poses go back into the workspace through the inverse of the transform that
    placed them, fitted from the starting scene's arm xy against the parts' true centres (the
    same affine map for every part, so the fit is exact to rounding).
    """
    start = {o["id"]: o["xyz"][:2] for o in scene.get("objects", [])}
    ids = [f"{prefix}#{k}" for k in range(len(centers)) if f"{prefix}#{k}" in start]
    src = np.array([[*centers[index(i)], 1.0] for i in ids]).reshape(-1, 3)
    dst = np.array([start[i] for i in ids]).reshape(-1, 2)
    if len(ids) < 3 or np.linalg.matrix_rank(src) < 3:
        return {}  # too few parts (or all in a line) to recover the map: no drawing from poses
    m = np.linalg.lstsq(src, dst, rcond=None)[0].T  # arm = m[:, :2] @ ws + m[:, 2]
    lin_inv = np.linalg.inv(m[:, :2])
    out = {}
    for o in state.get("objects", []):
        oid = str(o.get("id", ""))
        if o.get("where") != "table" or not oid.startswith(f"{prefix}#"):
            continue
        ws = lin_inv @ (np.asarray(o["xyz"][:2], float) - m[:, 2])
        t = math.radians(float(o.get("body_yaw", 0.0)))
        d = lin_inv @ np.array([math.cos(t), math.sin(t)])
        out[index(oid)] = (float(ws[0]), float(ws[1]),
                                            math.degrees(math.atan2(d[1], d[0])))
    return out
