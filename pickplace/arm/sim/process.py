"""Start and stop the simulated controller process; build its scene from ground truth."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pickplace.arm.planner import Transform, body_yaw_arm
from pickplace.arm.sim.world import PHYSICS_KEYS
from pickplace.data.yolo import meta_of
from pickplace.errors import UserError

MM_PER_CM = 10.0


def scene_objects(truth: Sequence[Mapping], transform: Transform, z: float, prefix: str):
    """Ground-truth objects (label, center_cm) placed in the arm frame, as the sim wants them.

    A truth that knows the part (`shape` in cm, `angle_deg` in the image) also gives the
    physics world its size in mm and its body's yaw in the arm frame.
    """
    out = []
    for k, o in enumerate(truth):
        ob = {"id": f"{prefix}#{k}", "label": o.get("label"),
              "xyz": [*transform.apply(o["center_cm"]), float(z)]}
        if o.get("shape"):  # a part is as large as it is: real cm, whatever the transform
            ob["shape"] = {k2: (v * MM_PER_CM if k2 != "kind" else v)
                           for k2, v in o["shape"].items()}
        if o.get("angle_deg") is not None:
            ob["body_yaw"] = round(body_yaw_arm(float(o["angle_deg"]), transform), 3)
        out.append(ob)
    return out


def truth_from(cfg) -> tuple | None:
    """`scene=`'s objects when it names a file (read now, so a bad one is said before anything
    opens), else None (`auto`: each scene's own meta; null: none)."""
    scene = cfg["scene"]
    return tuple(read_truth(str(scene))) if scene not in (None, "auto") else None


def read_truth(scene: str | Path) -> list[dict]:
    """The objects of a scene file (`{"objects": [{"label", "center_cm": [x, y]}, ...]}`, the
    sim's ground truth); a UserError naming `scene=` when it is missing or not such a file."""
    p = Path(scene).expanduser()
    if not p.is_file():
        raise UserError(f"scene={scene}: no such file")
    try:
        d = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise UserError(f"scene={scene}: not a scene file (cannot read it: {e})") from None
    except json.JSONDecodeError as e:
        raise UserError(f"scene={scene}: not a scene file (not JSON: {e.msg}, line {e.lineno})"
                        ) from None
    objs = d.get("objects") if isinstance(d, dict) else None
    if not isinstance(objs, list):
        raise UserError(f'scene={scene}: not a scene file (no "objects" list)')
    for k, o in enumerate(objs):
        c = o.get("center_cm") if isinstance(o, dict) else None
        if not (isinstance(c, list) and len(c) == 2
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in c)):
            raise UserError(f'scene={scene}: not a scene file (object {k} has no "center_cm": '
                            "[x, y])")
    return objs


def truth_for(image: str | Path, shapes: bool = False) -> list[dict] | None:
    """The objects of a synthetic scene image from `<root>/meta/<split>.json`, if there is one.

    With `shapes` (the physics world), for a scene the generator can lay out again (`config`
    in its meta, the paper's look) each object also gets its part's size (`shape`, cm) and the
    body's angle in the image.
    """
    p = Path(image)
    meta = meta_of(p)
    if not meta.is_file():
        return None
    try:
        d = json.loads(meta.read_text())
    except (json.JSONDecodeError, OSError):
        return None
    for i, im in enumerate(d.get("images", [])):
        if im.get("file") == p.name:
            truth = [{"label": o["label"], "center_cm": o["center_cm"]} for o in im["objects"]]
            for t, s in zip(truth, (shapes and _shapes(p, d, i, im["objects"])) or [],
                            strict=False):
                t.update(s)
            return truth
    return None


def _shapes(image: Path, meta: Mapping, i: int, objects: Sequence[Mapping]) -> list[dict] | None:
    """Each part's kind, size (cm) and image angle, from the scene's layout laid out again (the
    sim camera's, which draws the same scene)."""
    from pickplace.arm.sim.camera import Camera

    if "config" not in meta or meta.get("split") != "scenes":
        return None
    cam = Camera(image, meta, i)
    if cam.cfg.tray or i >= len(cam.counts):  # tray frames: their own layout code and scale
        return None
    parts = cam.layout().parts
    s = cam.cfg.look.px_per_cm
    if len(parts) != len(objects) or any(
            p.kind != o.get("kind") or math.dist((p.cx / s, p.cy / s), o["center_cm"]) > 1e-3
            for p, o in zip(parts, objects, strict=False)):
        return None  # not the layout this image was drawn from
    return [{"shape": {"kind": p.kind, "length": p.length / s, "width": p.width / s,
                       "lead": p.lead_len / s, "lead_w": p.lead_w / s},
             "angle_deg": math.degrees(p.angle)} for p in parts]


class SimProcess:
    """`python -m pickplace.arm.sim` as a child process; `url` is where a port opens it."""

    def __init__(self, protocol: str, state: Path, scene: Path | None, arm: Mapping[str, Any]):
        sim = arm["sim"]
        # --arm: the controller takes every setting from deploy's own composed config (limits,
        # home, timing, radii, world and physics); --parent: it ends when this process does,
        # even killed (it holds the pty)
        args = [sys.executable, "-m", "pickplace.arm.sim", "--protocol", protocol,
                "--parent", str(os.getpid()), "--state", str(state), "--arm", json.dumps(arm)]
        if scene is not None:
            args += ["--scene", str(scene)]
        args += ["--socket", "0"] if sim["transport"] == "socket" else ["--pty"]
        if sim["echo"]:
            args += ["--echo"]
        for k, v in (sim.get("faults") or {}).items():
            if v is not None:
                args += [f"--{k.replace('_', '-')}", str(int(v))]
        self.state = state
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().split() if self.proc.stdout else []
        if len(line) != 2 or line[0] not in ("PTY", "SOCKET"):
            self.stop()
            raise RuntimeError(f"simulated controller did not start (said {line!r})")
        self.url = line[1]

    def stop(self) -> dict | None:
        """Stop the process (it writes its state on the way out) and return that state."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:  # the physics world first carries out the motion it acknowledged
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        for _ in range(20):
            try:
                return json.loads(self.state.read_text())
            except (OSError, json.JSONDecodeError):
                time.sleep(0.05)
        return None


def write_scene(path: Path, objects: list[dict], bins: Mapping, arm: Mapping) -> Path:
    """The sim's starting scene; the point world's objects carry only id, label and xyz."""
    path.parent.mkdir(parents=True, exist_ok=True)
    sim = arm["sim"]
    if arm["world"] != "physics":
        objects = [{k: v for k, v in o.items() if k not in PHYSICS_KEYS} for o in objects]
    path.write_text(json.dumps({
        "objects": objects, "bins": {k: list(v) for k, v in bins.items()},
        "grip_radius": sim["grip_radius"], "bin_radius": sim["bin_radius"],
        "grip_z_tol": sim["grip_z_tol"],
    }))
    return path


def score(state: Mapping, bins: Mapping) -> dict:
    """Where each object ended up against its true label: right bin, wrong bin, left behind."""
    right = wrong = left = alone = 0
    for o in state.get("objects", []):
        where = o.get("where")
        if o.get("label") not in bins:
            alone += where == "table"
            wrong += where != "table"
        elif where == f"bin:{o['label']}":
            right += 1
        elif str(where).startswith("bin:"):
            wrong += 1
        else:
            left += 1
    objs = state.get("objects", [])
    present = sum(1 for o in objs if o.get("label") in bins)
    # Parts of no sorted class (OTHER distractors): where they should stay is the table.
    others = sum(1 for o in objs if o.get("label") not in bins)
    return {"present": present, "right": right, "wrong": wrong, "left": left,
            "unsorted_left_alone": alone, "others": others, "others_in_bins": others - alone,
            "counts": state.get("counts", {})}
