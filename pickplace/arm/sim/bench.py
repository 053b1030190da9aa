"""The simulated cell's side of a run (`arm=sim`): what the real cell (arm/cell.py) asks of it.

A session's controller is a simulated one, started as its own process behind a pty (or a
socket); a still's world is its scene's ground truth, laid out in the arm frame; after a job the
sim camera looks again at what is left (arm/sim/looks.py); and what landed in which bin is
scored. A real arm has none of this: the cell is given no bench, and never imports the sim.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pickplace.arm.planner import Heights, Transform
from pickplace.arm.sim import looks
from pickplace.arm.sim.process import (
    SimProcess,
    read_truth,
    scene_objects,
    score,
    truth_for,
    write_scene,
)
from pickplace.arm.transport import Disconnected, open_port
from pickplace.errors import UserError


def scene_file(state: Path) -> Path:
    """The sim's starting scene beside its state file (what the sim camera compares against)."""
    return state.with_name(state.name.replace(".state", ".scene"))


class SimBench:
    """The simulator behind one run: its controllers, worlds, looks again and scores."""

    def __init__(self, arm: Mapping[str, Any], world: Transform, heights: Heights):
        self.arm, self.world_transform, self.heights = arm, world, heights

    def controller(self, state: Path, scene: Path | None):
        """(port, stop): a fresh simulated controller starting from `scene` (or empty), writing
        its state to `state`; `stop()` ends it and gives its final state."""
        sim = SimProcess(self.arm["protocol"], state, scene, self.arm)
        try:
            port = open_port(sim.url, self.arm["baud"], self.arm["parity"])
        except Disconnected as e:
            sim.stop()
            raise UserError(f"arm.port={self.arm['port']}: {e}") from None
        return port, sim.stop

    def world(self, name: str, state: Path, resume: bool, scene: str | None,
              truth: tuple | None) -> Path | None:
        """The sim's world: a previous state when resuming, else the ground truth of the scene."""
        if resume and state.is_file():
            return state
        objects = None
        if scene == "auto":  # the physics world also wants each part's size and angle
            objects = truth_for(name, shapes=self.arm.get("world") == "physics")
        elif scene:
            objects = list(truth) if truth is not None else read_truth(scene)
        if objects is None:
            print(f"deploy: {name}: no ground truth for the sim (scene=); it holds no objects")
            return None
        objs = scene_objects(objects, self.world_transform, self.heights.pick_z, Path(name).stem)
        return write_scene(scene_file(state), objs, self.arm["bins"], self.arm)

    def camera(self, name: str, state: Path, scene: Path | None):
        """The sim camera for looking at still `name` again, or None."""
        start = scene_file(state)  # resumed, `scene` is the last state: the start is beside it
        return looks.camera_for(name, start if scene and start.is_file() else None)

    def next_look(self, name: str, k: int, fin: dict | None, cam, done: list):
        return looks.next_look(name, k, fin, cam, done)

    def resume_look(self, name: str, state: Path, cam) -> np.ndarray | None:
        """The sim camera's view of the table now, from the sim's last state, or None."""
        import json

        try:
            fin = json.loads(state.read_text())
        except (OSError, json.JSONDecodeError):
            return None
        return looks.resume_look(name, fin, cam)

    def report(self, name: str, state: dict | None) -> dict:
        """What the sim's final state says of the sorting, said in one line and returned."""
        if state is None:
            print(f"deploy: {name}: the simulator left no state file")
            return {}
        s = score(state, self.arm["bins"])
        s["truth"] = bool(state.get("objects"))  # a sim without ground truth holds no objects
        counts = dict(sorted(s["counts"].items()))
        if not s["truth"]:
            print(f"deploy: {name}: sim final state {counts}; it held no objects (no ground "
                  "truth), so the sorting is not scored")
            return s
        print(f"deploy: {name}: sim final state {counts}; "
              f"{s['right']}/{s['present']} objects in the right bin, {s['wrong']} wrong, "
              f"{s['left']} left on the table")
        return s

