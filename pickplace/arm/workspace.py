"""Where a pixel of the cell's camera lies in cm: the cell's, not the model's.

An export carries the workspace of its training frames; its scale is the model's input scale (how
big a part looks to it), not the camera of whatever cell runs it. So the cell decides, in this
order: the user's `workspace.calibration=FILE` (the camera's homography, from
`python -m pickplace.calibrate` or the Calibrate page) or `workspace=NAME` group; on the
simulated arm, each synthetic still's own scene meta (`meta/<split>.json`: its scale, or the
homography of a tilted or framed frame); else the export's, said, since it is then a guess.
The cell says in one line which it uses and where it came from, and notes a model trained at a
scale far from the cell's.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from pickplace.data.yolo import meta_of
from pickplace.vision.calibration import Calibration
from pickplace.vision.locate import WorkspaceSpec

FAR = 1.25  # a cell whose scale differs from the model's by more than this factor is noted


@lru_cache(maxsize=64)
def _meta(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def scene_workspace(image: str | Path) -> WorkspaceSpec | None:
    """A synthetic still's own workspace from the meta beside it, or None (not a synthetic
    frame). A framed or tray frame's record has its cm -> frame px homography (`cm_to_px`); a
    plain scene is the workspace at the meta's scale."""
    p = Path(image)
    meta = _meta(meta_of(p))
    if not meta or "images" not in meta:
        return None
    rec = next((r for r in meta["images"] if r.get("file") == p.name), None)
    if rec is None:
        return None
    if rec.get("cm_to_px") is not None:
        size_cm = tuple(float(v) for v in meta.get("workspace_cm") or (1.0, 1.0))
        cal = Calibration(np.linalg.inv(np.asarray(rec["cm_to_px"], np.float64)),
                          (int(rec["width"]), int(rec["height"])), size_cm,
                          path=f"{p.name}'s scene meta")
        return WorkspaceSpec(cal.px_per_cm, calibration=cal)
    s = rec.get("px_per_cm", meta.get("px_per_cm"))
    return WorkspaceSpec(float(s)) if s else None


def given(workspace) -> bool:
    """Whether the user chose the workspace (`workspace=NAME` or `workspace.calibration=`)."""
    return bool(workspace) and any(v is not None for v in dict(workspace).values())


def describe(ws: WorkspaceSpec) -> str:
    if ws.calibration is not None:
        return (f"{ws.calibration.path or 'a calibration'} ({ws.calibration.px_per_cm:.2f} px/cm "
                "at the frame centre)")
    return f"{ws.px_per_cm:.2f} px/cm"


def scale_note(model_ppcm: float, cell_ppcm: float) -> str | None:
    """A line when the model was trained at a scale far from the cell's, else None."""
    k = cell_ppcm / model_ppcm
    if 1 / FAR <= k <= FAR:
        return None
    return (f"note: the model was trained on frames of {model_ppcm:.2f} px/cm, this cell's are "
            f"{cell_ppcm:.2f} px/cm (x{k:.2f}): parts look {'bigger' if k > 1 else 'smaller'} "
            "to it than they did in training")


class CellWorkspace:
    """Sets the predictor's workspace for each look and says, once, which it is."""

    def __init__(self, predictor, chosen: bool, sim: bool, prog: str = "deploy"):
        self.p, self.chosen, self.sim, self.prog = predictor, chosen, sim, prog
        self.export = predictor.ws if predictor is not None else None
        self.model_ppcm = (float(predictor.bundle.meta["workspace"]["px_per_cm"])
                           if predictor is not None else None)
        self.said: set[str] = set()
        self.source = "the export (its training data's scale)"
        if predictor is not None and chosen:
            self.source = "the given workspace"
            self._say("given", f"workspace: {describe(predictor.ws)}, as given")

    def _say(self, key: str, line: str) -> None:
        if key not in self.said:
            self.said.add(key)
            print(f"{self.prog}: {line}")
            note = scale_note(self.model_ppcm, self.p.ws.px_per_cm)
            if note and f"note{self.p.ws.px_per_cm:.3f}" not in self.said:
                self.said.add(f"note{self.p.ws.px_per_cm:.3f}")
                print(f"{self.prog}: {note}")

    def look(self, name: str, stream: bool) -> None:
        """Before detecting in `name`'s frame."""
        if self.p is None or self.chosen:
            return
        ws = scene_workspace(name) if self.sim and not stream else None
        if ws is not None:
            self.p.set_workspace(ws)
            self.source = "each synthetic scene's own meta"
            self._say("scene", f"workspace: each synthetic scene's own (its meta: "
                      f"{describe(ws)}); the export's {self.export.px_per_cm:.2f} px/cm is the "
                      "model's input scale only")
            return
        self.p.set_workspace(self.export)
        self.source = "the export (its training data's scale)"
        self._say("export", f"workspace: no calibration given: the export's "
                  f"{self.export.px_per_cm:.2f} px/cm (its training frames') is taken for this "
                  "camera; calibrate it (python -m pickplace.calibrate) or give workspace=NAME")
