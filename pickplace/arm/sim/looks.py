"""Looking again: after a job on a synthetic still, the sim camera shows the table as it is now.

A real cell photographs the tray again after sorting; a part that a touching neighbour hid then
lies alone. On the sim this needs the scene's generator settings (the sim camera) and the sim's
final state: the parts still where they lay are rendered again, the rest are gone.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def camera_for(name: str, scene: Path | None):
    """(camera, starting scene) for looking again at `name`, or None when it cannot be shown."""
    from pickplace.arm.sim.camera import Camera

    cam = Camera.for_image(name) if scene is not None else None
    if cam is None:
        print(f"deploy: {name}: no synthetic scene for the sim camera to re-render; one pass")
        return None
    return cam, json.loads(scene.read_text())


def next_look(name: str, k: int, fin: dict | None, cam, done: list) -> np.ndarray | None:
    """The scene as the sim camera sees it before look `k`, or None when there is no need."""
    from pickplace.arm.sim.camera import poses_in_image, still_in_place

    if not done or fin is None:
        return None  # the last look moved nothing: another would see the same
    camera, start = cam
    if fin.get("world") == "physics":  # parts lie where the physics left them: draw them there
        poses = poses_in_image(fin, start, Path(name).stem, camera.centers)
        img = camera.capture_at(poses) if poses else None
        if img is not None:
            print(f"deploy: {name}: pass {k}: looking again at the {len(poses)} part(s) left, "
                  "drawn where they lie now")
            return img
    keep, moved = still_in_place(fin, start, Path(name).stem)
    if moved:
        print(f"deploy: {name}: {len(moved)} part(s) dropped off their place and not in a bin "
              f"({moved[0]}...): the sim camera cannot show them; no pass {k}")
        return None
    if not keep:
        return None
    print(f"deploy: {name}: pass {k}: looking again at the {len(keep)} part(s) left")
    return camera.capture(keep)


def resume_look(name: str, fin: dict, cam) -> np.ndarray | None:
    """The table as the sim camera sees it when a resumed run comes back to `name` (`fin`: the
    sim's last state), or None when it cannot be drawn. A part that lies away from its place
    in the point world cannot be drawn and stays where it is; one in the gripper is not on the
    table. What is drawn is all the next plan knows: a pick of unknown outcome is not replayed."""
    from pickplace.arm.sim.camera import poses_in_image, still_in_place

    camera, start = cam
    stem = Path(name).stem
    if fin.get("world") == "physics":
        poses = poses_in_image(fin, start, stem, camera.centers)
        img = camera.capture_at(poses) if poses else None
        if img is not None:
            print(f"deploy: {name}: resume: looking again at the {len(poses)} part(s) on the "
                  "table, drawn where they lie now")
            return img
    keep, moved = still_in_place(fin, start, stem)
    if moved:
        print(f"deploy: {name}: resume: {len(moved)} part(s) lie away from their place "
              f"({moved[0]}...): the sim camera cannot show them; they stay there")
    print(f"deploy: {name}: resume: looking again at the {len(keep)} part(s) still in place")
    return camera.capture(keep)
